# A faulty device on the bus sends 200 random frames a second (random ids, none of the robot's,
# random payloads) for half a minute: every real frame still arrives, the mission goes on.
faults:
  - {at_s: 2.0, kind: can_garbage, rate: 200, duration_s: 30.0}
