# The left controller's heartbeat stops for a second mid-leg: zero to both nodes in that tick,
# the fault latches; the pad acknowledges (Start) and resumes (A).
pad: heartbeat-loss.pad.yaml  # the operator's part
faults:
  - {at_s: 3.0, kind: heartbeat_loss, node: left, duration_s: 1.0}
