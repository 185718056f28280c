"""Studies: scenarios x variants x planners x seeds, one episode per task in pooled worker
processes, every finished episode committed at once to a DuckDB file (coordinating process).

Layer: above the composition root (a worker composes its episode with ``react_cosim.orchestrate.compose``,
in-process), below
the CLI. The coordinator imports DuckDB and never libsumo; workers import libsumo and never
DuckDB (or pyarrow).
"""
