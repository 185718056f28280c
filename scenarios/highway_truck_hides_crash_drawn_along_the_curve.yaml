# The REACT paper's motivating scene with the crash drawn per seed: the ego follows a truck on the
# highway; somewhere between 1800 and 2600 m along its route (200 to 1000 m into the S-curve,
# drawn per seed) a crash blocks their lane: a rear-end crash (two in three seeds, by weight) or a
# stalled car. The truck driver notices late and swerves into the next lane 15 m
# before the wreck, which only then becomes visible to the ego. The trigger distance is drawn
# between 140 and 180 m. The RSU stands 450 m into the curve; placement studies move it.
version: 1
name: highway_truck_hides_crash_drawn_along_the_curve
description: >
  Ego follows a truck on the highway; a crash drawn per seed (place along 800 m of road, type,
  trigger distance) blocks their lane; the truck swerves away at the last moment and reveals it.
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
    type: {rear_end: 2, stalled_vehicle: 1}
    trigger: {ego: ego0, distance_m: [140, 180]}
    region:
      route_span: {ego: ego0, from_m: 1800, to_m: 2600}
      lane: 1
    duration_s: 90
    occluder: {actor: truck0, to_lane: 2, swerve_distance_m: 15}
rsus:
  - id: rsu0
    at: {edge: hw_e_curve, pos_m: 450, offset_m: 8}
    height_m: 6
    sensing_radius_m: 150
    comm_range_m: 600
