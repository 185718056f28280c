# Downtown junction C1. A car races north on column C, hidden from the ego by the corner
# building, runs its red light and hits the car in front of the ego broadside.
version: 1
name: downtown_red_light_runner_behind_building_corner
description: >
  Crash around a building corner: a red-light runner hidden by a building hits the car ahead of
  the ego inside the downtown junction.
network: ../sumo_networks/downtown/downtown.net.xml
buildings: ../sumo_networks/downtown/downtown.poly.xml
duration_s: 90
step_length_s: 0.1
seeds: "0:20"
conditions: clear_sunset
demand:
  flows:
    - {id: bg_row1_e, route: [left1A1, A1B1, B1C1, C1D1, D1E1, E1right1], vehicles_per_hour: 350, depart_lane: random}
    - {id: bg_row1_w, route: [right1E1, E1D1, D1C1, C1B1, B1A1, A1left1], vehicles_per_hour: 350, depart_lane: random}
    - {id: bg_colc_s, route: [top2C4, C4C3, C3C2, C2C1, C1C0, C0bottom2], vehicles_per_hour: 250, depart_lane: random}
actors:
  - {id: car0, vtype: passenger, route: [B1C1, C1D1, D1E1, E1right1], depart_s: 46, depart_lane: 1, depart_pos_m: 18, depart_speed_mps: 12, lane_changes: false}
egos:
  - id: ego0
    route: [B1C1, C1D1, D1E1, E1right1]
    depart_s: 46
    depart_lane: 1
    depart_pos_m: 0
    depart_speed_mps: 12
    planner: {time_headway_s: 1.0}
incidents:
  - id: runner
    type: side_impact
    trigger: {ego: ego0, distance_m: 110}
    edge: C1D1
    lane: 1
    pos_m: 1
    duration_s: 60
    victim: car0
    striker_route: [C0C1, C1C2]
    striker_lane: 0
    striker_depart_pos_m: 40
rsus:
  - id: rsu0
    at: {edge: C1D1, pos_m: 3, offset_m: 8}
    height_m: 6
    sensing_radius_m: 150
    comm_range_m: 600
    detection: {conflict_ttc_s: 3.0}
