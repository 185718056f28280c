# Priority T-junction T. The ego drives straight through on the major road behind a van. A car
# from the minor road (the T's stem) ignores its give-way line, turns right into the ego's lane and
# hits the van at the junction exit; the wreck blocks the exit a second ahead of the ego. The safe
# move is to stop before entering the junction.
version: 1
name: intersection_crash_just_past_t_junction_exit
description: >
  Crash at the exit of the T-junction: a car from the minor road fails to give way and hits the van
  the ego follows, right where the ego leaves the junction.
network: ../sumo_networks/intersection/intersection.net.xml
duration_s: 70
step_length_s: 0.1
seeds: "0:20"
conditions: wet_noon
demand:
  flows:
    - {id: bg_ct, route: [c2t, t2e], vehicles_per_hour: 500, depart_lane: random}
    - {id: bg_et, route: [e2t, t2c], vehicles_per_hour: 500, depart_lane: random}
    - {id: bg_stem, route: [ts2t, t2e], vehicles_per_hour: 150}
actors:
  - {id: van0, vtype: van, route: [c2t, t2e], depart_s: 5, depart_lane: 0, depart_speed_mps: 16, lane_changes: false}
egos:
  - id: ego0
    route: [c2t, t2e]
    depart_s: 6.3
    depart_lane: 0
    depart_speed_mps: 16
    planner: {time_headway_s: 1.0}
incidents:
  - id: give_way_violation
    type: side_impact
    trigger: {ego: ego0, distance_m: 130}
    edge: t2e
    lane: 0
    pos_m: 1
    duration_s: 50
    victim: van0
    striker_route: [ts2t, t2e]
    striker_lane: 0
    striker_depart_pos_m: 360
rsus:
  - id: rsu0
    at: {edge: t2e, pos_m: 10, offset_m: 8}
    height_m: 6
    sensing_radius_m: 150
    comm_range_m: 600
    detection: {conflict_ttc_s: 3.0}
