# A small parameter sweep: Park & Kuipers' k1 on the demo mission, over the same three seeds.
missions: [missions/demo.yaml]
runs: 3
scenario:
  gps_model: [rtk_fixed, rtk_float]
  compass_offset_deg: {uniform: [0, 7]}
params: {navigation.k1: [0.8, 1.2]}
