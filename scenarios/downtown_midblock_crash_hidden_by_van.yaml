# Downtown grid, two lanes each way. Mid-block, a parked car pulls out 25 m in front of the van
# the ego follows and stalls; the van driver does not react, rams it and stops dead a second ahead
# of the ego, which could not see the stalled car behind the van. The RSU flags the stalled car
# 0.3 s after it stops.
version: 1
name: downtown_midblock_crash_hidden_by_van
description: >
  Mid-block crash downtown right in front of the ego: a car pulls out in front of the van the ego
  follows, the van hits it and stops dead.
network: ../sumo_networks/downtown/downtown.net.xml
buildings: ../sumo_networks/downtown/downtown.poly.xml
duration_s: 60
step_length_s: 0.1
seeds: "0:20"
conditions: clear_noon
demand:
  flows:
    - {id: bg_row1_e, route: [A1B1, B1C1, C1D1, D1E1, E1right1], vehicles_per_hour: 400, depart_lane: random}
    - {id: bg_row1_w, route: [right1E1, E1D1, D1C1, C1B1, B1A1, A1left1], vehicles_per_hour: 400, depart_lane: random}
    - {id: bg_colb_n, route: [bottom1B0, B0B1, B1B2, B2B3, B3B4, B4top1], vehicles_per_hour: 300, depart_lane: random}
actors:
  - {id: van0, vtype: van, route: [A1B1, B1C1, C1D1, D1E1, E1right1], depart_s: 3, depart_lane: 0, depart_pos_m: 20, depart_speed_mps: 13, lane_changes: false}
egos:
  - id: ego0
    route: [A1B1, B1C1, C1D1, D1E1, E1right1]
    depart_s: 3
    depart_lane: 0
    depart_pos_m: 0
    depart_speed_mps: 13
    planner: {time_headway_s: 1.0}
incidents:
  - id: pull_out
    type: rear_end
    victim: van0
    pull_out_ahead_m: 25
    trigger: {ego: ego0, distance_m: 60}
    edge: A1B1
    lane: 0
    pos_m: 110
    duration_s: 45
rsus:
  - id: rsu0
    at: {edge: A1B1, pos_m: 100, offset_m: 8}
    height_m: 6
    sensing_radius_m: 150
    comm_range_m: 600
    detection: {stationary_delay_s: 0.3}
