# Thirty seconds without GPS mid-leg: the robot holds, and resumes by itself when fixes return.
faults:
  - {at_s: 5.0, kind: gps_dropout, duration_s: 30.0}
