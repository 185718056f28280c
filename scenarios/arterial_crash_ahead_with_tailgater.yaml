# A generated three-lane arterial (sumo_networks/arterial, netgenerate). Two cars crash (rear-end) in
# the ego's middle lane 100 m ahead of it; a tailgater with worn brakes (it enters 1 s after the
# ego) closes up and follows the ego at 0.4 s.
# The lanes either side are free; the crash is in plain view from 80 m, and the RSU reports it
# 0.6 s late.
version: 1
name: arterial_crash_ahead_with_tailgater
description: >
  On a generated three-lane arterial a rear-end crash blocks the ego's lane some 55 m ahead of it
  when it happens, the RSU reports it 0.6 s late; the lanes beside are free and a tailgater with
  worn brakes (3.5 m/s^2) follows the ego at 0.4 s. Expected: the best planner changes lane and
  strikes nothing (no collision) and arrives; braking hard at the alert (alert_brake) stops in the
  lane and gets the ego struck from behind by the tailgater in most seeds, while the nominal stack,
  which sees the crash and brakes more gently, mostly escapes.
network: ../sumo_networks/arterial/arterial.net.xml
family: other
duration_s: 75
step_length_s: 0.1
seeds: "0:20"
conditions: clear_noon
demand:
  flows:
    - {id: bg_west, route: [C0B0, B0A0], vehicles_per_hour: 900, depart_lane: random}
actors:
  - {id: tail0, route: [A0B0, B0C0], depart_s: 2, depart_lane: 1, depart_pos_m: 10, depart_speed_mps: 25,
     lane_changes: false, speed_factor: 0.95, tau_s: 0.4, max_decel_mps2: 3.5}
egos:
  - id: ego0
    route: [A0B0, B0C0]
    depart_s: 1
    depart_lane: 1
    depart_pos_m: 30
    depart_speed_mps: 25
    planner: {desired_speed_mps: 25}
incidents:
  - id: crash
    type: rear_end
    trigger: {ego: ego0, distance_m: 100}
    edge: A0B0
    lane: 1
    pos_m: 500
    duration_s: 50
rsus:
  - id: rsu0
    at: {edge: A0B0, pos_m: 450, offset_m: 8}
    height_m: 6
    sensing_radius_m: 150
    comm_range_m: 600
    detection: {delay_s: 0.6}
