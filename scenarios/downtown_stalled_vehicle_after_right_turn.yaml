# Downtown, night. The ego turns right at junction B1 onto column B northbound. A stalled car
# stands in the right lane a few metres past the corner, hidden by the building until the turn.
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
    - {id: bg_colb_n, route: [bottom1B0, B0B1, B1B2, B2B3, B3B4, B4top1], vehicles_per_hour: 300, depart_lane: random}
egos:
  - id: ego0
    route: [left1A1, A1B1, B1B2, B2B3, B3B4, B4top1]
    depart_s: 4
    depart_lane: 0
    depart_speed_mps: 12
incidents:
  - id: stalled
    type: stalled_vehicle
    trigger: {ego: ego0, distance_m: 150}
    edge: B1B2
    lane: 0
    pos_m: 6
    duration_s: 60
