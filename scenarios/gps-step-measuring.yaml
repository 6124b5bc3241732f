# RTK fixed jumps 2.1 m for a minute while the first plot is being measured: the measurement goes
# on where the robot stands (the wheels say it has not moved) and is flagged; the mission holds
# before it moves on, until GPS and dead reckoning agree again.
gps: {model: rtk_fixed, rate_hz: 5}
faults:
  - {at_s: 30.0, kind: gps_jump, dx_m: -2.0, dy_m: 0.5, duration_s: 60.0}
