# RTK is lost mid-leg for twenty seconds (DGPS, with its own offset), then comes back: the shift
# after each quality change is accepted within a bounded time and the mission completes.
gps: {model: rtk_fixed, rate_hz: 5}
faults:
  - {at_s: 4.0, kind: gps_quality, quality: dgps, duration_s: 20.0}
