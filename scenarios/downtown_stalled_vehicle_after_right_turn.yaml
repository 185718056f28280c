# Downtown, wet night. The ego turns right at junction B1 (eastbound A1B1 -> southbound B1B0).
# A stalled car stands in the right lane just past the corner, hidden by the corner building
# until the ego is already turning.
version: 1
name: downtown_stalled_vehicle_after_right_turn
description: >
  Stalled vehicle just after a right turn downtown, hidden by the corner building, at night.
network: ../sumo_networks/downtown/downtown.net.xml
buildings: ../sumo_networks/downtown/downtown.poly.xml
duration_s: 80
step_length_s: 0.1
seeds: "0:20"
conditions: wet_night
demand:
  flows:
    - {id: bg_row1_e, route: [left1A1, A1B1, B1C1, C1D1, D1E1, E1right1], vehicles_per_hour: 350, depart_lane: random}
    - {id: bg_colb_s, route: [top1B4, B4B3, B3B2, B2B1, B1B0, B0bottom1], vehicles_per_hour: 300, depart_lane: random}
egos:
  - id: ego0
    route: [A1B1, B1B0, B0bottom1]
    depart_s: 46
    depart_lane: 0
    depart_speed_mps: 12
incidents:
  - id: stalled
    type: stalled_vehicle
    trigger: {ego: ego0, distance_m: 150}
    edge: B1B0
    lane: 0
    pos_m: 1
    duration_s: 30
rsus:
  - id: rsu0
    at: {edge: B1B0, pos_m: 5, offset_m: 8}
    height_m: 6
    sensing_radius_m: 150
    comm_range_m: 600
