version: 1
name: rsu_placement_drawn_highway
description: >
  Where roadside units should stand when the crash can happen anywhere along 800 m of the highway
  S-curve (drawn per seed): candidates every 150 m along the curve and the straight before it,
  each with a 150 m sensing radius and a 300 m radio range; the rule planner against the nominal
  baseline. Run it with 'react-cosim place rsu_placement_drawn_highway --budget 3'.
scenarios: [highway_truck_hides_crash_drawn_along_the_curve]
seeds: "0:20"
planners: [rule]
baseline: nominal
rsu_candidates:
  every_m: 150
  edges: [hw_e_b, hw_e_curve]
rsu: {sensing_radius_m: 150, comm_range_m: 300}
