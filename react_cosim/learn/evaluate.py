"""``react-cosim eval-model``: offline metrics of a model on a data set split, as the paper's
tables report them: minADE at 1 s and 2 s, minFDE (m), mIOU and VPQ of the predicted vs reference
ego footprint over the horizon, format failure rate, per-query latency p50/p95 (ms).

Predicted and reference trajectories are the nominal plan plus the predicted / reference
residuals (ego frame). With one sample per query, min over modes equals the single prediction.
``ablate`` blanks one input at a time: ``bev`` (both rasters black), ``hazard`` (the prompt's
hazard field emptied), ``nav`` (waypoints and nominal plan emptied), ``ego`` (history and speed
emptied), to show which inputs the model reads.
"""
from __future__ import annotations

import re
import time

import numpy as np

from react_cosim.learn import dataset
from react_cosim.learn.train import load_pairs
from react_cosim.report import metrics
from react_cosim.report.results import percentile
from react_cosim.scenario.settings import VlmSettings
from react_cosim.vehicle.vlm import model as vm

ABLATIONS = ("none", "bev", "hazard", "nav", "ego")


def ablate_prompt(text: str, what: str) -> str:
    """Blank one field of a compact prompt (``H:``, ``N:`` and ``W:``, or ``S:`` and ``v``)."""
    if what == "hazard":
        return re.sub(r"H:[^.]*\.", "H:.", text)
    if what == "nav":
        return re.sub(r"W:[^.]*\.", "W:.", re.sub(r"N:[^.]*\.", "N:.", text))
    if what == "ego":
        return re.sub(r"v-?\d+/", "v/", re.sub(r"S:[^.]*\.", "S:.", text))
    return text


def evaluate(data_dir, model_dir: str, split: str = "val", ablate: str = "none", limit: int = 0,
             opts: VlmSettings | None = None) -> dict:
    """Decode every sample of ``split`` (the first ``limit`` if set) and return the offline metrics: minADE at
    1 s and 2 s and minFDE (m), mIOU and VPQ (%), format failure rate, latency p50/p95 (ms)."""
    if ablate not in ABLATIONS:
        raise ValueError(f"--ablate {ablate}: expected one of {', '.join(ABLATIONS)}")
    opts = opts or VlmSettings(model=model_dir)
    if opts.prompt != "compact" and ablate in ("hazard", "nav", "ego"):
        raise ValueError("--ablate hazard|nav|ego works on the compact prompt")
    samples = dataset.load_samples(data_dir, split)
    if limit:
        samples = samples[:limit]
    if not samples:
        raise ValueError(f"{data_dir}/{split}.jsonl has no samples")
    runner = vm.get_runner(opts, len(samples[0]["residuals"]))
    pairs = load_pairs(data_dir, samples)
    key = "prompt_compact" if opts.prompt == "compact" else "prompt_full"
    a1, a2, fd, ious, tubes, lat, fails = [], [], [], [], [], [], 0
    t0 = time.perf_counter()
    for rec, pair in zip(samples, pairs):
        if ablate == "bev":
            pair = np.zeros_like(pair)
        pred, _, _, ms = runner.residuals(ablate_prompt(rec[key], ablate), pair, len(rec["residuals"]))
        lat.append(ms)
        if pred is None:
            fails += 1
            pred = [(0.0, 0.0)] * len(rec["residuals"])  # the fallback: the nominal plan
        nom = np.asarray([r[1:3] for r in rec["nominal"]], dtype=float)
        p_xy, r_xy = nom + np.asarray(pred), nom + np.asarray(rec["residuals"], dtype=float)
        a1.append(metrics.ade(p_xy, r_xy, 2))
        a2.append(metrics.ade(p_xy, r_xy, 4))
        fd.append(metrics.fde(p_xy, r_xy))
        per, tube = metrics.footprint_iou(p_xy, r_xy)
        ious.append(float(np.mean(per)))
        tubes.append(tube)
    return {"model": str(runner.dir), "data": str(data_dir), "split": split, "ablate": ablate, "samples": len(samples),
            "minADE_1s_m": round(float(np.mean(a1)), 3), "minADE_2s_m": round(float(np.mean(a2)), 3),
            "minFDE_m": round(float(np.mean(fd)), 3), "mIOU": round(100 * float(np.mean(ious)), 2),
            "VPQ": round(metrics.vpq(tubes), 2), "format_failure_rate": round(fails / len(samples), 4),
            "latency_ms_p50": round(percentile(lat, 50) or 0.0, 2), "latency_ms_p95": round(percentile(lat, 95) or 0.0, 2),
            "wall_s": round(time.perf_counter() - t0, 1)}
