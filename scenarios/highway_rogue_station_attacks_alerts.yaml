# Attack scenario: the truck-on-curve scene of highway_truck_hides_rear_end_on_curve.yaml plus a
# rogue roadside transmitter that sends forged, unknown-key, replayed, stale, out-of-area and
# malformed alerts at 5 Hz. Every one must be rejected; the ego's results must not change.
version: 1
name: highway_rogue_station_attacks_alerts
description: >
  Rogue V2X station attacking the ego with forged, replayed, stale, out-of-area and malformed
  alerts during the truck-on-curve rear-end scene.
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
attackers:
  - id: rogue0
    at: {edge: hw_e_curve, pos_m: 250, offset_m: 25}
    comm_range_m: 800
    rate_hz: 5
    kinds: [forged, unknown_key, replayed, stale, out_of_area, malformed]
