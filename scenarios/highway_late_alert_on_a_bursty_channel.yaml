# The REACT paper's scene made harder: the ego follows a truck into the S-curve, a rear-end crash
# blocks their lane and the truck swerves away 15 m before it. The RSU reports the crash 0.8 s
# late and its channel loses messages in bursts (Gilbert-Elliott: 40 % lost on average, every
# message lost in the bad state), so the first alert that gets through comes late.
version: 1
name: highway_late_alert_on_a_bursty_channel
description: >
  A rear-end crash in the ego's lane on the highway curve, hidden by the truck ahead until it
  swerves 15 m before the wreck; the RSU reports 0.8 s late over a channel that loses messages in
  bursts, so the first alert to arrive leaves little room. Expected: the best planner reacts at the
  first accepted alert (a lane change away from the wreck) and strikes nothing in most seeds; the
  nominal stack, which waits to see the wreck, strikes it in most seeds, and so does a planner that
  only brakes gently (alert_brake) or answers late (rule with a 2.5 s latency) in about half.
network: ../sumo_networks/highway/highway.net.xml
duration_s: 100
step_length_s: 0.1
seeds: "0:20"
conditions: clear_sunset
demand:
  flows:
    - {id: bg_east, route: [hw_e_a, hw_e_merge, hw_e_b, hw_e_curve, hw_e_c], vehicles_per_hour: 1200, depart_lane: random}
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
    trigger: {ego: ego0, distance_m: 105}
    edge: hw_e_curve
    lane: 1
    pos_m: 450
    duration_s: 60
    occluder: {actor: truck0, to_lane: 2, swerve_distance_m: 15}
rsus:
  - id: rsu0
    at: {edge: hw_e_curve, pos_m: 450, offset_m: 8}
    height_m: 6
    sensing_radius_m: 150
    comm_range_m: 600
    detection: {delay_s: 0.8}
channel: {loss_model: gilbert_elliott, ge_p_good_to_bad: 0.2, ge_p_bad_to_good: 0.3, ge_loss_good: 0.0, ge_loss_bad: 1.0}
