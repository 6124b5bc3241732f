# The left controller drops to Switch On Disabled for a second mid-leg, without an EMCY (an
# interlock opened): both wheels get zero in the tick it is seen; the operator acknowledges and resumes.
pad: drive-disable.pad.yaml
faults:
  - {at_s: 3.0, kind: drive_disable, node: left, duration_s: 1.0}
