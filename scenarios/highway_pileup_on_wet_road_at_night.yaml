# Night, rain: onboard sensing reaches about 40 m while stopping from highway speed takes more
# than 100 m. A four-car pile-up blocks the two right-hand lanes after the on-ramp.
version: 1
name: highway_pileup_on_wet_road_at_night
description: >
  Multi-vehicle pile-up across two lanes on a rainy night; the ego's sensors see it far too late.
network: ../sumo_networks/highway/highway.net.xml
duration_s: 90
step_length_s: 0.1
seeds: "0:20"
conditions: rainy_night
demand:
  flows:
    - {id: bg_east, route: [hw_e_a, hw_e_merge, hw_e_b, hw_e_curve, hw_e_c], vehicles_per_hour: 1500, depart_lane: random}
    - {id: bg_west, route: [hw_w_c, hw_w_curve, hw_w_b, hw_w_merge, hw_w_a], vehicles_per_hour: 1500, depart_lane: random}
egos:
  - id: ego0
    route: [hw_e_a, hw_e_merge, hw_e_b, hw_e_curve, hw_e_c]
    depart_s: 5
    depart_lane: 0
    depart_speed_mps: 25
    planner: {time_headway_s: 1.5}
incidents:
  - id: pileup
    type: pileup
    trigger: {ego: ego0, distance_m: 220}
    edge: hw_e_b
    lanes: [0, 1]
    vehicles_per_lane: 2
    pos_m: 400
    duration_s: 70
rsus:
  - id: rsu0
    at: {edge: hw_e_b, pos_m: 400, offset_m: 8}
    height_m: 6
    sensing_radius_m: 150
    comm_range_m: 600
