# The pad is lost while the operator drives by hand: the robot stops within 100 ms. The pad comes
# back, A resumes the mission.
pad: pad-lost-manual.pad.yaml  # the operator's part
faults:
  - {at_s: 4.0, kind: pad_loss, duration_s: 2.0}
