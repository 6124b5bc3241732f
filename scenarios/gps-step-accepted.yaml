# RTK fixed steps 1.2 m and stays (a moved base station): the mission holds, inconsistent, until the
# operator accepts the GPS solution with Y; the plots measured after it say so.
pad: gps-step-accepted.pad.yaml
gps: {model: rtk_fixed, rate_hz: 5}
faults:
  - {at_s: 5.0, kind: gps_jump, dx_m: 0.0, dy_m: 1.2}
