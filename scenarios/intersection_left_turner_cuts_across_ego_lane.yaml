# Signalized junction C, east-west green. An oncoming car turns left across the ego's path
# without yielding and hits the car in front of the ego inside the junction.
version: 1
name: intersection_left_turner_cuts_across_ego_lane
description: >
  Left-turn conflict: an oncoming left-turner fails to yield and collides with the car ahead of
  the ego in the junction; the ego is 1-2 s behind.
network: ../sumo_networks/intersection/intersection.net.xml
duration_s: 80
step_length_s: 0.1
seeds: "0:20"
conditions: cloudy_sunset
demand:
  flows:
    - {id: bg_we, route: [w2c, c2t, t2e], vehicles_per_hour: 450, depart_lane: random}
    - {id: bg_ew, route: [e2t, t2c, c2w], vehicles_per_hour: 450, depart_lane: random}
    - {id: bg_ns, route: [n2c, c2s], vehicles_per_hour: 300, depart_lane: random}
actors:
  - {id: car0, vtype: passenger, route: [w2c, c2t, t2e], depart_s: 20, depart_lane: 1, depart_speed_mps: 15, lane_changes: false}
egos:
  - id: ego0
    route: [w2c, c2t, t2e]
    depart_s: 21.3
    depart_lane: 1
    depart_speed_mps: 15
    planner: {time_headway_s: 1.0}
incidents:
  - id: left_turn
    type: side_impact
    trigger: {ego: ego0, distance_m: 110}
    edge: c2t
    lane: 1
    pos_m: 1
    duration_s: 60
    victim: car0
    striker_route: [t2c, c2s]
    striker_lane: 1
    striker_depart_pos_m: 500
rsus:
  - id: rsu0
    at: {edge: c2t, pos_m: 5, offset_m: 8}
    height_m: 6
    sensing_radius_m: 150
    comm_range_m: 600
    detection: {conflict_ttc_s: 3.0}
