# A small parameter sweep: the parking settle time and the Park & Kuipers k1 over the same seeds.
missions: [missions/demo.yaml]
runs: 10
scenario:
  gps_model: [rtk_fixed, rtk_float]
  compass_offset_deg: {uniform: [0, 7]}
params: {navigation.k1: [0.8, 1.0, 1.2], navigation.settle_s: [0.5, 1.0]}
