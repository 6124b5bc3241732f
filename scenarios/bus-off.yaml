# The adapter goes bus-off for a second: reported, counted, reopened; the mission goes on.
faults:
  - {at_s: 5.0, kind: bus_off, duration_s: 1.0}
