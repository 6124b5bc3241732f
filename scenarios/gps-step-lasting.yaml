# RTK fixed jumps 1.8 m for 40 s on the way to the first plot, quality unchanged: odometry shows no
# such motion, so localisation is inconsistent and the mission holds until GPS and dead reckoning
# agree again; no plot is relocated.
gps: {model: rtk_fixed, rate_hz: 5}
faults:
  - {at_s: 5.0, kind: gps_jump, dx_m: 1.5, dy_m: 1.0, duration_s: 40.0}
