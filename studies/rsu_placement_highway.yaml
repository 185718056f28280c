version: 1
name: rsu_placement_highway
description: >
  Where along the curve (hw_e_curve, 1213 m) the roadside unit stands, and how far it reaches:
  its position from the start of the curve and its communication range, rule planner against the
  nominal baseline.
scenarios: [highway_truck_hides_rear_end_on_curve]
seeds: "0:20"
planners: [rule]
baseline: nominal
grid:
  rsus.0.at.pos_m: [150, 300, 450, 600, 900]
  rsus.0.comm_range_m: [50, 150, 600]
