# RTK fixed steps 1.2 m and stays (a moved base station) and no operator is there: the mission
# holds, inconsistent, for the robot's localisation.inconsistent_hold_s (60 s); then the GPS
# solution is accepted (localisation.then: accept_gps) and the mission completes.
gps: {model: rtk_fixed, rate_hz: 5}
faults:
  - {at_s: 5.0, kind: gps_jump, dx_m: 0.0, dy_m: 1.2}
