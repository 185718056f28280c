# Two hazards on one route: a car has broken down in the ego's middle lane on the first straight,
# and 900 m further on, as the ego approaches, a pile-up blocks the middle and left lanes. Each has
# an RSU of its own.
version: 1
name: highway_two_wrecks_in_succession
description: >
  Two hazards in succession on the highway: a stalled car in the ego's middle lane, then, 900 m on,
  a pile-up that blocks the middle and left lanes as the ego approaches, leaving only the right
  lane. Expected: the best planner passes the first wreck in a free lane and then the pile-up in
  the right lane (no collision), and gets past both; braking for the first alert (alert_brake) or
  for what it sees (nominal) stops the ego behind the first wreck.
network: ../sumo_networks/highway/highway.net.xml
duration_s: 120
step_length_s: 0.1
seeds: "0:20"
conditions: clear_noon
demand:
  flows:
    - {id: bg_west, route: [hw_w_c, hw_w_curve, hw_w_b, hw_w_merge, hw_w_a], vehicles_per_hour: 1200, depart_lane: random}
egos:
  - id: ego0
    route: [hw_e_a, hw_e_merge, hw_e_b, hw_e_curve]
    depart_s: 1
    depart_lane: 1
    depart_pos_m: 100
    depart_speed_mps: 25
    planner: {desired_speed_mps: 25}
incidents:
  - id: breakdown
    type: stalled_vehicle
    trigger: {time_s: 1}
    edge: hw_e_a
    lane: 1
    pos_m: 600
    duration_s: 100
  - id: pileup
    type: pileup
    trigger: {ego: ego0, distance_m: 200}
    edge: hw_e_b
    lane: 1
    lanes: [1, 2]
    vehicles_per_lane: 1
    pos_m: 450
    duration_s: 80
rsus:
  - id: rsu0
    at: {edge: hw_e_a, pos_m: 550, offset_m: 8}
    height_m: 6
    sensing_radius_m: 150
    comm_range_m: 600
  - id: rsu1
    at: {edge: hw_e_b, pos_m: 400, offset_m: 8}
    height_m: 6
    sensing_radius_m: 150
    comm_range_m: 600
