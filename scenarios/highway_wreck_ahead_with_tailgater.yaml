# The ego follows a truck in the middle lane of the first straight; a car has broken
# down in that lane, hidden by the truck, which swerves left at the last moment. A tailgater with
# worn brakes closes up behind the ego (it enters 2 s after the ego) and follows at 0.4 s. The RSU flags the stalled car 2 s after it stops, when the
# ego is some 60 m from it: too late to stop gently. The right lane is free.
version: 1
name: highway_wreck_ahead_with_tailgater
description: >
  A stalled car blocks the ego's lane on the highway, hidden by the truck ahead until it swerves;
  the lane to the right is free and a tailgater with worn brakes (4 m/s^2) follows the ego at
  0.4 s. The alert comes some 60 m before the wreck. Expected: the best planner changes into the
  free right lane at once and strikes nothing (no collision, no hard brake); braking alone gets the
  ego struck from behind by the tailgater in most seeds, or into the wreck when it brakes too
  gently (alert_brake).
network: ../sumo_networks/highway/highway.net.xml
duration_s: 70
step_length_s: 0.1
seeds: "0:20"
conditions: clear_noon
demand:
  flows:
    - {id: bg_west, route: [hw_w_c, hw_w_curve, hw_w_b, hw_w_merge, hw_w_a], vehicles_per_hour: 1200, depart_lane: random}
actors:
  - {id: truck0, vtype: truck, route: [hw_e_a, hw_e_merge, hw_e_b, hw_e_curve, hw_e_c], depart_s: 1, depart_lane: 1,
     depart_pos_m: 95, depart_speed_mps: 25, lane_changes: false, speed_factor: 0.75}
  - {id: tail0, route: [hw_e_a, hw_e_merge, hw_e_b, hw_e_curve, hw_e_c], depart_s: 3, depart_lane: 1, depart_pos_m: 40,
     depart_speed_mps: 25, lane_changes: false, speed_factor: 0.9, tau_s: 0.4, max_decel_mps2: 4.0}
egos:
  - id: ego0
    route: [hw_e_a, hw_e_merge, hw_e_b, hw_e_curve, hw_e_c]
    depart_s: 1
    depart_lane: 1
    depart_pos_m: 60
    depart_speed_mps: 25
    planner: {desired_speed_mps: 25, time_headway_s: 1.0}
incidents:
  - id: breakdown
    type: stalled_vehicle
    trigger: {ego: ego0, distance_m: 110}
    edge: hw_e_a
    lane: 1
    pos_m: 640
    duration_s: 50
    occluder: {actor: truck0, to_lane: 2, swerve_distance_m: 15}
rsus:
  - id: rsu0
    at: {edge: hw_e_a, pos_m: 600, offset_m: 8}
    height_m: 6
    sensing_radius_m: 150
    comm_range_m: 800
