# The right controller overheats during the first measurement. The fault stays while the heatsink
# is above its limit: an early acknowledge is refused, a later one (cooled) is accepted.
pad: emcy-overtemperature.pad.yaml  # the operator's part
faults:
  - {at_s: 20.0, kind: emcy, node: right, fault: overtemperature}
