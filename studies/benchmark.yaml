version: 1
name: benchmark
description: >
  Issue 28's benchmark: every packaged scenario (the twelve earlier scenes and the eight where
  braking is not the answer), the nominal stack as the paired baseline against the REACT planners
  (alert_brake, rule, vlm) and the privileged bounds (alert_oracle: the best any planner can do with
  the alerts it gets; oracle: with full knowledge from the incident's trigger), 20 evaluation seeds.
  The bounds are bounds, never REACT. Validates once the bound planners are registered.
scenarios: ["../scenarios/*.yaml"]
seeds: "0:20"
planners: [alert_brake, rule, vlm, alert_oracle, oracle]
baseline: nominal
