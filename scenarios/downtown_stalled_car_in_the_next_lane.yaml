# Downtown, two lanes each way. A car has broken down in the left lane of the block the ego drives
# through in the right lane; the RSU at the block flags it and the alert passes every check (it is
# on the ego's route, ahead, in the relevance area, fresh), but the ego's own lane stays free.
version: 1
name: downtown_stalled_car_in_the_next_lane
description: >
  A stalled car stands in the left lane of a downtown block; the ego drives through in the right
  lane, which is free. The RSU's alerts are valid (on the route, ahead, fresh) but call for no
  brake. Expected: the best planner keeps its lane and speed (no collision, no hard brake) and
  arrives as early as the nominal stack; braking for any alert (alert_brake) stops the ego short of
  the block for nothing and costs it the arrival.
network: ../sumo_networks/downtown/downtown.net.xml
buildings: ../sumo_networks/downtown/downtown.poly.xml
duration_s: 130
step_length_s: 0.1
seeds: "0:20"
conditions: clear_noon
demand:
  flows:
    - {id: bg_row1_w, route: [right1E1, E1D1, D1C1, C1B1, B1A1, A1left1], vehicles_per_hour: 400, depart_lane: random}
    - {id: bg_colb_n, route: [bottom1B0, B0B1, B1B2, B2B3, B3B4, B4top1], vehicles_per_hour: 300, depart_lane: random}
    - {id: bg_colc_s, route: [top2C4, C4C3, C3C2, C2C1, C1C0, C0bottom2], vehicles_per_hour: 300, depart_lane: random}
egos:
  - id: ego0
    route: [A1B1, B1C1, C1D1, D1E1, E1right1]
    depart_s: 2
    depart_lane: 0
    depart_pos_m: 5
    depart_speed_mps: 12
incidents:
  - id: breakdown
    type: stalled_vehicle
    trigger: {time_s: 1}
    edge: B1C1
    lane: 1
    pos_m: 80
    duration_s: 95
rsus:
  - id: rsu0
    at: {edge: B1C1, pos_m: 75, offset_m: 8}
    height_m: 6
    sensing_radius_m: 150
    comm_range_m: 600
    validity_s: 10
