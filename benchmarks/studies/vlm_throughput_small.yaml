version: 1
name: vlm_throughput_small
description: >
  The small study of benchmarks/vlm_throughput.py: three packaged scenarios (one per network
  family), the VLM planner alone (no baseline), evaluation seeds 0:8.
scenarios:
  - ../../scenarios/highway_truck_hides_rear_end_on_curve.yaml
  - ../../scenarios/intersection_crash_just_past_t_junction_exit.yaml
  - ../../scenarios/downtown_midblock_crash_hidden_by_van.yaml
seeds: "0:8"
planners: [vlm]
