# The bus goes off for a second (a short, a babbling node): every reopen of the adapter finds it
# still off; heartbeats stop, both controllers' master-heartbeat watch trips. The operator
# acknowledges (Start) and resumes (A) once it is back.
pad: bus-off.pad.yaml
faults:
  - {at_s: 5.0, kind: bus_off, duration_s: 1.0}
