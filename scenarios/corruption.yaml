# 1 % of the NMEA and IMU bytes corrupted for a minute: bad sentences and packets are counted
# and dropped, the mission completes.
faults:
  - {at_s: 0.0, kind: nmea_corruption, rate: 0.01, duration_s: 60.0}
  - {at_s: 0.0, kind: imu_corruption, rate: 0.01, duration_s: 60.0}
