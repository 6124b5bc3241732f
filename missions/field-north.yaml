# A geodetic mission: waypoints by latitude/longitude around a datum (WGS84).
name: field-north
datum: {lat: 59.6650, lon: 10.7790}
defaults: {speed_mps: 1.2, tolerance_m: 0.05, tolerance_deg: 2.0, measure_s: 30}
waypoints:
  - {id: row-1, lat: 59.66505, lon: 10.77920, heading_deg: 90, tasks: [lower_chamber, measure, raise_chamber]}
  - {id: row-2, lat: 59.66512, lon: 10.77935, heading_deg: 180, tasks: [lower_chamber, {measure_s: 20}, raise_chamber]}
  - {id: park, x: 0.0, y: 0.0, heading_deg: 270}
