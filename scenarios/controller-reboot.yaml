# The right controller reboots mid-leg (a brown-out): boot-up, factory settings. It is configured
# and started again; the operator acknowledges and resumes.
pad: controller-reboot.pad.yaml
faults:
  - {at_s: 3.0, kind: controller_reboot, node: right}
