# The REACT paper's motivating scene: the ego follows a truck on a curved highway. Two cars have
# crashed (rear-end) in the ego's lane in the S-curve; the truck driver notices late and swerves
# into the next lane 25 m before the wreck, which only then becomes visible to the ego.
version: 1
name: highway_truck_hides_rear_end_on_curve
description: >
  Ego follows a truck into the highway S-curve; a rear-end crash blocks their lane; the truck
  swerves away at the last moment and reveals the wreck.
network: ../sumo_networks/highway/highway.net.xml
duration_s: 110
step_length_s: 0.1
seeds: "0:20"
conditions: clear_sunset
demand:
  flows:
    - {id: bg_east, route: [hw_e_a, hw_e_merge, hw_e_b, hw_e_curve, hw_e_c], vehicles_per_hour: 1700, depart_lane: random}
    - {id: bg_ramp, route: [ramp_in, hw_e_merge, hw_e_b, hw_e_curve, hw_e_c], vehicles_per_hour: 250}
    - {id: bg_west, route: [hw_w_c, hw_w_curve, hw_w_b, hw_w_merge, hw_w_a], vehicles_per_hour: 1500, depart_lane: random}
actors:
  - id: truck0
    vtype: truck
    route: [hw_e_a, hw_e_merge, hw_e_b, hw_e_curve, hw_e_c]
    depart_s: 8
    depart_lane: 1
    depart_speed_mps: 22
    lane_changes: false
egos:
  - id: ego0
    route: [hw_e_a, hw_e_merge, hw_e_b, hw_e_curve, hw_e_c]
    depart_s: 10
    depart_lane: 1
    depart_speed_mps: 22
    planner: {time_headway_s: 1.0}
incidents:
  - id: crash
    type: rear_end
    trigger: {ego: ego0, distance_m: 160}
    edge: hw_e_curve
    lane: 1
    pos_m: 450
    duration_s: 90
    occluder: {actor: truck0, to_lane: 2, swerve_distance_m: 15}
rsus:
  - id: rsu0
    at: {edge: hw_e_curve, pos_m: 450, offset_m: 8}
    height_m: 6
    sensing_radius_m: 150
    comm_range_m: 600
