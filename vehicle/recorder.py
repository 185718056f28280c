"""Training samples from the closed loop (``react-cosim dataset``): every ``every_steps``-th
REACT query of an ego is written with its instruction, aligned prompts (full and compact), BEV
pair, the reference planner's short chain-of-thought and its residual answer.

Layout under ``dir``: ``bev/<sample id>_t0.png`` (now) and ``_t1.png`` (dt ago), and one JSONL file
per ego-episode ``parts/<scenario>_seed<seed>_<ego>.jsonl`` (``react-cosim dataset`` merges them
into ``samples.jsonl``; the fields are listed in docs/dataset.md). No torch.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from react_cosim.scenario.settings import RecordSettings
from react_cosim.vehicle.react import bev, prompt
from react_cosim.vehicle.vlm import chat
from react_cosim.wire.messages import EgoEpisode, Sensor


class Recorder:
    """Writes the recorded REACT queries of one ego-episode (see the module docstring)."""

    def __init__(self, episode_msg: EgoEpisode, options: RecordSettings):
        self.dir = Path(options.dir)
        self.every = max(1, options.every_steps)
        self.msg = episode_msg
        self.seed = int(episode_msg.seed)
        self.ego = episode_msg.ego_id
        self.scenario = episode_msg.scenario
        (self.dir / "bev").mkdir(parents=True, exist_ok=True)
        (self.dir / "parts").mkdir(parents=True, exist_ok=True)
        self.path = self.dir / "parts" / f"{self.scenario}_seed{self.seed}_{self.ego}.jsonl"
        self._fh = open(self.path, "w", encoding="utf-8")
        self.n_queries = 0

    def due(self) -> bool:
        """Count one REACT query; True when it is one to record (every ``every``-th, the first included)."""
        self.n_queries += 1
        return (self.n_queries - 1) % self.every == 0

    def add(self, sensor: Sensor, ctx: prompt.Context, pair: np.ndarray, backend, dw, driver: str | None = None) -> None:
        """Record one REACT query (call it when ``due()``): ``backend``'s answer ``dw`` (None means
        keep the nominal plan) and reasoning; ``driver``: the planner that drives the ego when it is
        not ``backend`` (states from another policy, labelled by the reference planner)."""
        sid = f"{self.scenario}_s{self.seed}_{self.ego}_k{int(sensor.step):05d}"
        residuals = [[0.0, 0.0] for _ in ctx.nominal] if dw is None else [[float(a), float(b)] for a, b in dw]
        names = [f"bev/{sid}_t0.png", f"bev/{sid}_t1.png"]
        bev.save_png(self.dir / names[0], pair[0])
        bev.save_png(self.dir / names[1], pair[1])
        reason = getattr(backend, "reason", "") or ""
        rec = {"id": sid, "scenario": self.scenario, "seed": self.seed, "ego_id": self.ego, "step": int(sensor.step),
               "t_s": float(sensor.t_s), "instruction": prompt.INSTRUCTION.format(dt=0.5, tick=10.0),
               "prompt_full": prompt.build(ctx, "full"), "prompt_compact": prompt.build(ctx, "compact"),
               "reasoning": reason, "residuals": [[round(a, 3), round(b, 3)] for a, b in residuals],
               "target": chat.target_text(reason, residuals), "reference_planner": backend.name,
               "driving_planner": driver or backend.name,
               "nominal": [list(r) for r in ctx.nominal], "speed_mps": ctx.speed_mps,
               "hazards": [list(h) for h in ctx.hazards], "bev": names}
        self._fh.write(json.dumps(rec, separators=(",", ":")) + "\n")
        self._fh.flush()

    def close(self) -> None:
        """Close the episode's JSONL file."""
        self._fh.close()
