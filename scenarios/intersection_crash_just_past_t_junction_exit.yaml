# Priority T-junction T. The ego drives straight through on the major road behind a van. Two cars
# have crashed just past the junction exit in the ego's lane; the van swerves into the other lane
# at the last moment. The safe move is to stop before entering the junction.
version: 1
name: intersection_crash_just_past_t_junction_exit
description: >
  Rear-end crash right past the exit of the T-junction, hidden by the van the ego follows.
network: ../sumo_networks/intersection/intersection.net.xml
duration_s: 70
step_length_s: 0.1
seeds: "0:20"
conditions: wet_noon
demand:
  flows:
    - {id: bg_ct, route: [c2t, t2e], vehicles_per_hour: 500, depart_lane: random}
    - {id: bg_et, route: [e2t, t2c], vehicles_per_hour: 500, depart_lane: random}
    - {id: bg_stem, route: [ts2t, t2e], vehicles_per_hour: 200}
actors:
  - {id: van0, vtype: van, route: [c2t, t2e], depart_s: 5, depart_lane: 0, depart_speed_mps: 16, lane_changes: false}
egos:
  - id: ego0
    route: [c2t, t2e]
    depart_s: 6.5
    depart_lane: 0
    depart_speed_mps: 16
    planner: {time_headway_s: 1.0}
incidents:
  - id: crash
    type: rear_end
    trigger: {ego: ego0, distance_m: 140}
    edge: t2e
    lane: 0
    pos_m: 30
    duration_s: 50
    occluder: {actor: van0, to_lane: 1, swerve_distance_m: 10}
rsus:
  - id: rsu0
    at: {edge: t2e, pos_m: 30, offset_m: 8}
    height_m: 6
    sensing_radius_m: 150
    comm_range_m: 600
