# The ego comes down the on-ramp behind a van. A crash blocks the acceleration lane where the ramp
# joins the highway; the van swerves into the main lane 12 m before it.
version: 1
name: highway_crash_in_onramp_merge
description: >
  Rear-end crash in the on-ramp merge (acceleration lane), hidden by the van the ego follows.
network: ../sumo_networks/highway/highway.net.xml
duration_s: 70
step_length_s: 0.1
seeds: "0:20"
conditions: wet_sunset
demand:
  flows:
    - {id: bg_east, route: [hw_e_a, hw_e_merge, hw_e_b, hw_e_curve, hw_e_c], vehicles_per_hour: 1500, depart_lane: random}
    - {id: bg_west, route: [hw_w_c, hw_w_curve, hw_w_b, hw_w_merge, hw_w_a], vehicles_per_hour: 1200, depart_lane: random}
actors:
  - {id: van0, vtype: van, route: [ramp_in, hw_e_merge, hw_e_b, hw_e_curve], depart_s: 10, depart_lane: 0, depart_speed_mps: 20, lane_changes: false}
egos:
  - id: ego0
    route: [ramp_in, hw_e_merge, hw_e_b, hw_e_curve]
    depart_s: 11.5
    depart_lane: 0
    depart_speed_mps: 20
    planner: {time_headway_s: 1.0}
incidents:
  - id: merge_crash
    type: rear_end
    trigger: {ego: ego0, distance_m: 170}
    edge: hw_e_merge
    lane: 0
    pos_m: 120
    duration_s: 50
    occluder: {actor: van0, to_lane: 1, swerve_distance_m: 12}
