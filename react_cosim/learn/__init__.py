"""Learning path of the VLM planner: data set building (runs the closed loop through ``orchestrate.run``)
and the sample reader, chain-of-thought SFT training, offline evaluation.

Runs in the CLI process; torch and transformers are imported by ``train`` and ``evaluate`` only.
May import every layer below it (orchestrate, sim, vehicle, rsu, wire, report, scenario, world).
"""
