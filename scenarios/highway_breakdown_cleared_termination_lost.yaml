# A car breaks down in the ego's lane on the highway; the RSU flags it and the ego, 400 m short of
# it, accepts the alerts. Twenty seconds later the car starts again and drives away; the RSU ends
# the event and sends its termination DENM, which the channel loses (termination_loss_p: 1). The
# RSU's alerts are valid for 60 s, so the ego holds a hazard that is no longer there.
version: 1
name: highway_breakdown_cleared_termination_lost
description: >
  A breakdown in the ego's lane clears (the car drives away) while the ego is still 350 m short of
  it, and the RSU's termination message is lost on the channel, so the ego's accepted alert stays
  valid for the 60 s of its validity. Expected: the best planner, which knows the road is clear,
  keeps its lane and speed (no collision, no hard brake) and arrives as early as the nominal stack;
  braking for the stale alert (alert_brake) stops the ego for nothing and costs it the arrival.
network: ../sumo_networks/highway/highway.net.xml
duration_s: 120
step_length_s: 0.1
seeds: "0:20"
conditions: clear_noon
demand:
  flows:
    - {id: bg_east, route: [hw_e_a, hw_e_merge, hw_e_b, hw_e_curve, hw_e_c], vehicles_per_hour: 600, depart_lane: 0}
    - {id: bg_west, route: [hw_w_c, hw_w_curve, hw_w_b, hw_w_merge, hw_w_a], vehicles_per_hour: 1200, depart_lane: random}
egos:
  - id: ego0
    route: [hw_e_a, hw_e_merge, hw_e_b, hw_e_curve]
    depart_s: 1
    depart_lane: 1
    depart_pos_m: 300
    depart_speed_mps: 25
    planner: {desired_speed_mps: 25}
incidents:
  - id: breakdown
    type: stalled_vehicle
    trigger: {time_s: 1}
    edge: hw_e_b
    lane: 1
    pos_m: 100
    duration_s: 20
    clearance: drive_away
rsus:
  - id: rsu0
    at: {edge: hw_e_b, pos_m: 50, offset_m: 8}
    height_m: 6
    sensing_radius_m: 150
    comm_range_m: 1000
    validity_s: 60
channel: {termination_loss_p: 1.0}
