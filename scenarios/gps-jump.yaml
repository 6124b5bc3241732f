# A 5 m GPS jump for three seconds near the first plot: rejected by the gate, parking unaffected.
gps: {model: rtk_fixed, rate_hz: 5}
faults:
  - {at_s: 5.0, kind: gps_jump, dx_m: 5.0, dy_m: 0.0, duration_s: 3.0}
