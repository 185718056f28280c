version: 1
name: rsu_placement_drawn_downtown
description: >
  Where roadside units should stand downtown when the crash can happen on any of twelve streets
  (drawn per seed): a candidate in the middle of each block of columns B, C and D between rows 4
  and 1, and at the six junctions B3, C3, D3, B2, C2 and D2 (15 in all), each with a 150 m sensing radius and a 300 m radio range; the rule planner against
  the nominal baseline. Run it with 'react-cosim place rsu_placement_drawn_downtown --budget 3'.
scenarios: [downtown_van_hides_crash_on_a_drawn_street]
seeds: "0:20"
planners: [rule]
baseline: nominal
rsu_candidates:
  every_m: 130
  edges: [B4B3, C4C3, D4D3, B3B2, C3C2, D3D2, B2B1, C2C1, D2D1]
  list: [{edge: B4B3, pos_m: 128}, {edge: C4C3, pos_m: 128}, {edge: D4D3, pos_m: 128},
         {edge: B3B2, pos_m: 128}, {edge: C3C2, pos_m: 128}, {edge: D3D2, pos_m: 128}]
rsu: {sensing_radius_m: 150, comm_range_m: 300, detection: {stationary_delay_s: 0.3}}
