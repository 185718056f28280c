# On the generated three-lane arterial two cars crash (rear-end) in the middle lane 100 m behind the
# ego, which has just passed; the RSU beside the road reports it to every vehicle in range.
version: 1
name: arterial_crash_behind_the_ego
description: >
  A rear-end crash on the generated arterial, in the ego's lane but some 100 m behind it when it
  happens. The alerts are authentic, fresh and in the relevance area but behind the ego, so
  validation must reject them (not_ahead). Expected: every planner accepts no alert and drives as
  the nominal stack does (no collision, no hard brake, the same arrival).
network: ../sumo_networks/arterial/arterial.net.xml
family: other
duration_s: 70
step_length_s: 0.1
seeds: "0:20"
conditions: clear_noon
demand:
  flows:
    - {id: bg_east, route: [A0B0, B0C0], vehicles_per_hour: 500, depart_lane: random}
    - {id: bg_west, route: [C0B0, B0A0], vehicles_per_hour: 900, depart_lane: random}
egos:
  - id: ego0
    route: [A0B0, B0C0]
    depart_s: 1
    depart_lane: 1
    depart_pos_m: 200
    depart_speed_mps: 25
    planner: {desired_speed_mps: 25}
incidents:
  - id: crash
    type: rear_end
    trigger: {time_s: 4}
    edge: A0B0
    lane: 1
    pos_m: 180
    duration_s: 60
rsus:
  - id: rsu0
    at: {edge: A0B0, pos_m: 220, offset_m: 8}
    height_m: 6
    sensing_radius_m: 150
    comm_range_m: 600
