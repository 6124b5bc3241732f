# The IMU stream stops for ten seconds mid-leg: localisation is unhealthy, the robot holds and
# resumes by itself when the stream is back.
faults:
  - {at_s: 4.0, kind: imu_stop, duration_s: 10.0}
