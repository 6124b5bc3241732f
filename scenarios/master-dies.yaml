# The PC hangs for two seconds: no heartbeat, no RPDOs. The controllers go neutral by themselves
# (master-heartbeat consumer, RPDO timeout); when the PC is back, the fault is acknowledged.
pad: master-dies.pad.yaml  # the operator's part
faults:
  - {at_s: 3.0, kind: master_loss, duration_s: 2.0}
