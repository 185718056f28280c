# Signalized four-way junction C. The ego drives east behind a delivery van on a green light.
# A car coming from the south runs its red light and hits the van broadside inside the junction;
# the van stops dead 1-2 s ahead of the ego.
version: 1
name: intersection_red_light_runner_hits_van_ahead
description: >
  Red-light runner side impact inside the signalized junction, right in front of the ego, which
  follows a van through on green.
network: ../sumo_networks/intersection/intersection.net.xml
duration_s: 80
step_length_s: 0.1
seeds: "0:20"
conditions: clear_noon
demand:
  flows:
    - {id: bg_we, route: [w2c, c2t, t2e], vehicles_per_hour: 500, depart_lane: random}
    - {id: bg_ew, route: [e2t, t2c, c2w], vehicles_per_hour: 500, depart_lane: random}
    - {id: bg_ns, route: [n2c, c2s], vehicles_per_hour: 350, depart_lane: random}
    - {id: bg_sn, route: [s2c, c2n], vehicles_per_hour: 350, depart_lane: random}
actors:
  - {id: van0, vtype: van, route: [w2c, c2t, t2e], depart_s: 20, depart_lane: 1, depart_speed_mps: 14, lane_changes: false}
egos:
  - id: ego0
    route: [w2c, c2t, t2e]
    depart_s: 21.5
    depart_lane: 1
    depart_speed_mps: 14
    planner: {time_headway_s: 1.0}
incidents:
  - id: runner
    type: side_impact
    trigger: {ego: ego0, distance_m: 130}
    edge: c2t
    lane: 1
    pos_m: 1
    duration_s: 60
    victim: van0
    striker_route: [s2c, c2n]
    striker_lane: 0
    striker_depart_pos_m: 420
rsus:
  - id: rsu0
    at: {edge: c2t, pos_m: 5, offset_m: 8}
    height_m: 6
    sensing_radius_m: 150
    comm_range_m: 600
    detection: {conflict_ttc_s: 2.5}
