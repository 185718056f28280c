# Where the on-ramp joins the highway, a merging car has side-swiped a car in the rightmost
# through lane and both stand in that lane. The ego drives in that lane behind a truck, which
# swerves one lane left 20 m before the wreck; only then does the ego see it.
version: 1
name: highway_crash_in_onramp_merge
description: >
  Crash in the on-ramp merge area, in the rightmost through lane, hidden by the truck the ego
  follows until the truck swerves.
network: ../sumo_networks/highway/highway.net.xml
duration_s: 70
step_length_s: 0.1
seeds: "0:20"
conditions: wet_sunset
demand:
  flows:
    - {id: bg_east, route: [hw_e_a, hw_e_merge, hw_e_b, hw_e_curve, hw_e_c], vehicles_per_hour: 1500, depart_lane: random}
    - {id: bg_ramp, route: [ramp_in, hw_e_merge, hw_e_b], vehicles_per_hour: 300}
    - {id: bg_west, route: [hw_w_c, hw_w_curve, hw_w_b, hw_w_merge, hw_w_a], vehicles_per_hour: 1200, depart_lane: random}
actors:
  - {id: truck0, vtype: truck, route: [hw_e_a, hw_e_merge, hw_e_b, hw_e_curve], depart_s: 4, depart_lane: 0, depart_speed_mps: 24, lane_changes: false}
egos:
  - id: ego0
    route: [hw_e_a, hw_e_merge, hw_e_b, hw_e_curve]
    depart_s: 5.5
    depart_lane: 0
    depart_speed_mps: 24
    planner: {time_headway_s: 1.2}
incidents:
  - id: merge_crash
    type: rear_end
    trigger: {ego: ego0, distance_m: 170}
    edge: hw_e_merge
    lane: 1
    pos_m: 150
    duration_s: 50
    occluder: {actor: truck0, to_lane: 2, swerve_distance_m: 20}
rsus:
  - id: rsu0
    at: {edge: hw_e_merge, pos_m: 150, offset_m: 8}
    height_m: 6
    sensing_radius_m: 150
    comm_range_m: 600
