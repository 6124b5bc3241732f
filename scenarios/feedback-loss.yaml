# The left controller's velocity feedback stops for 1.5 s mid-leg (its heartbeat goes on): the
# drive trips and zeroes both wheels, odometry stops rather than read the stale wheel as a turn;
# the operator acknowledges and resumes.
pad: feedback-loss.pad.yaml
imu: {compass_offset_deg: 7.0}
faults:
  - {at_s: 4.0, kind: feedback_loss, node: left, duration_s: 1.5}
