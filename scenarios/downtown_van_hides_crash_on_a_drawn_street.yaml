# Downtown grid at a rainy night, two lanes each way. The ego follows a van down one of twelve
# north-south streets of columns B, C and D, drawn per seed (each equally likely): both start at the
# street's beginning at 3 s (the north-south lights are green until 42 s) and drive straight on.
# When the ego comes within 50 to 70 m (drawn) of a place 90 to 115 m along the street (drawn), a
# parked car pulls out 25 m in front of the van, which rams it and stops dead; the ego cannot see
# the car behind the van. The routes below are replaced by the drawn street and the road straight
# on from it. The RSU stands at junction C3, so it sees only the crashes near it; placement studies
# (studies/rsu_placement_drawn_downtown.yaml) move it or add more.
version: 1
name: downtown_van_hides_crash_on_a_drawn_street
description: >
  Mid-block crash right in front of the ego on one of twelve downtown streets drawn per seed: a car
  pulls out in front of the van the ego follows, the van hits it and stops dead.
network: ../sumo_networks/downtown/downtown.net.xml
buildings: ../sumo_networks/downtown/downtown.poly.xml
duration_s: 40
step_length_s: 0.1
seeds: "0:20"
conditions: rainy_night
demand:
  flows:
    - {id: bg_row3_e, route: [left3A3, A3B3, B3C3, C3D3, D3E3, E3right3], vehicles_per_hour: 300, depart_lane: random}
    - {id: bg_row4_w, route: [right4E4, E4D4, D4C4, C4B4, B4A4, A4left4], vehicles_per_hour: 300, depart_lane: random}
    - {id: bg_colb_s, route: [top1B4, B4B3, B3B2, B2B1, B1B0, B0bottom1], vehicles_per_hour: 300, depart_lane: random}
    - {id: bg_colc_n, route: [bottom2C0, C0C1, C1C2, C2C3, C3C4, C4top2], vehicles_per_hour: 300, depart_lane: random}
actors:
  - {id: van0, vtype: van, route: [B4B3, B3B2, B2B1, B1B0, B0bottom1], depart_s: 3,
     depart_lane: 0, depart_pos_m: 20, depart_speed_mps: 13, lane_changes: false}
egos:
  - id: ego0
    route: [B4B3, B3B2, B2B1, B1B0, B0bottom1]
    depart_s: 3
    depart_lane: 0
    depart_pos_m: 0
    depart_speed_mps: 13
    planner: {time_headway_s: 1.0}
incidents:
  - id: pull_out
    type: rear_end
    victim: van0
    pull_out_ahead_m: 25
    trigger: {ego: ego0, distance_m: [50, 70]}
    region:
      edges: [B4B3, C4C3, D4D3, B3B2, C3C2, D3D2, B1B2, C1C2, D1D2, B2B3, C2C3, D2D3]
      pos_m: [90, 115]
      lane: 0
      reroute: [ego0, van0]
      start_on_edge: true
      straight_on: true
    duration_s: 45
rsus:
  - id: rsu0
    at: {edge: C3C2, pos_m: 5, offset_m: 8}
    height_m: 6
    sensing_radius_m: 150
    comm_range_m: 300
    detection: {stationary_delay_s: 0.3}
