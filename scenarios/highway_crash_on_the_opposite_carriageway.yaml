# Two cars crash (rear-end) in the outer lane of the westbound carriageway while the ego drives
# east past it; the RSU in the median reports the crash to every vehicle in range.
version: 1
name: highway_crash_on_the_opposite_carriageway
description: >
  A rear-end crash on the opposite (westbound) carriageway, reported by an RSU in the median while
  the ego drives east past it. The alerts are authentic and fresh but not on the ego's route, so
  validation must reject them (not_ahead). Expected: every planner accepts no alert and drives as
  the nominal stack does (no collision, no hard brake, the same arrival).
network: ../sumo_networks/highway/highway.net.xml
duration_s: 115
step_length_s: 0.1
seeds: "0:20"
conditions: clear_noon
demand:
  flows:
    - {id: bg_east, route: [hw_e_a, hw_e_merge, hw_e_b, hw_e_curve, hw_e_c], vehicles_per_hour: 900, depart_lane: random}
    - {id: bg_west, route: [hw_w_c, hw_w_curve, hw_w_b, hw_w_merge, hw_w_a], vehicles_per_hour: 900, depart_lane: random}
egos:
  - id: ego0
    route: [hw_e_a, hw_e_merge, hw_e_b, hw_e_curve]
    depart_s: 1
    depart_lane: 1
    depart_pos_m: 300
    depart_speed_mps: 25
    planner: {desired_speed_mps: 25}
incidents:
  - id: crash
    type: rear_end
    trigger: {time_s: 30}
    edge: hw_w_b
    lane: 0
    pos_m: 300
    duration_s: 60
rsus:
  - id: rsu0
    at: {edge: hw_e_b, pos_m: 250, offset_m: -12}
    height_m: 6
    sensing_radius_m: 150
    comm_range_m: 600
