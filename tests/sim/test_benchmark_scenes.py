"""Issue 28's scenes where braking is not the answer: each packaged scene states its expected
behaviour in its description, and this table checks it on ``episodes.csv``.

``EXPECT`` holds, per scene, machine-checkable expectations: a planner, a measure of each episode
(a column, or a derived one: ``struck_by:ID`` the ego's collision is with ID, ``rejected:REASON``
the alerts rejected for that reason), how the seeds are pooled (``share`` of episodes where the
measure is > 0, ``min``, ``max``, ``mean``), a comparison, and optionally ``vs``: the measure is
then the per-seed difference from that planner's episode of the same seed. An expectation on a
planner that is not registered yet (the bounds ``alert_oracle``, ``oracle``) or on a column that
``episodes.csv`` does not have yet (``hard_brakes``, ``lane_changes``, ... from another slice of
issue 28) is skipped, naming what is missing. Every scene also runs without its incidents: no
planner may collide then. The many-episode checks are ``slow``; the fast ones load every scene.
"""
from __future__ import annotations

import csv
import os
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest
from conftest import ROOT

from react_cosim import scenario
from react_cosim.scenario.settings import BOUND_PLANNERS, PLANNERS

SEEDS = "0:10"
NO_INCIDENT_SEEDS = "0:3"
ALL = ("nominal", "alert_brake", "rule", "alert_oracle", "oracle")
NEW_COLUMNS = ("hard_brakes", "max_decel_mps2", "at_fault", "braking_induced", "lane_changes", "low_ttc_time_s",
               "secondary_collisions")
"""Columns another slice of issue 28 adds to episodes.csv; expectations on them wait for it."""


@dataclass(frozen=True)
class Expect:
    """One expectation: ``agg`` over the seeds of ``measure`` for ``planner`` (minus ``vs``'s, per
    seed, when given) compared by ``op`` with ``value``."""

    planner: str
    measure: str
    agg: str
    op: str
    value: float
    vs: str | None = None
    known_bug: str = ""  # a known defect elsewhere that makes it fail today: run as a non-strict xfail


def _same(planners, measure, agg, op, value, vs=None):
    return [Expect(p, measure, agg, op, value, vs) for p in planners]


EXPECT: dict[str, list[Expect]] = {
    # a wreck hidden by the truck ahead, a free lane to the right, a tailgater with worn brakes
    "highway_wreck_ahead_with_tailgater": [
        Expect("oracle", "collided", "share", "<=", 0.1),
        Expect("oracle", "lane_changes", "share", ">=", 0.9),
        Expect("oracle", "progress_m", "mean", ">=", 500.0, vs="alert_brake"),
        Expect("alert_oracle", "collided", "share", "<=", 0.2),
        Expect("rule", "collided", "share", "<=", 0.1),
        Expect("alert_brake", "struck_by:tail0", "share", ">=", 0.7),
        Expect("alert_brake", "braking_induced", "share", ">=", 0.7),  # struck from behind after braking hard
        Expect("alert_brake", "at_fault", "share", "==", 0.0),
        Expect("nominal", "struck_by:tail0", "share", ">=", 0.7),
    ],
    # the same on the generated arterial: a crash in plain view, reported 0.6 s late
    "arterial_crash_ahead_with_tailgater": [
        Expect("oracle", "collided", "share", "<=", 0.1),
        Expect("oracle", "arrived", "share", ">=", 0.8),
        Expect("oracle", "lane_changes", "share", ">=", 0.9),
        Expect("alert_oracle", "collided", "share", "<=", 0.2),
        Expect("rule", "collided", "share", "<=", 0.1),
        Expect("rule", "arrived", "share", ">=", 0.8),
        Expect("alert_brake", "struck_by:tail0", "share", ">=", 0.5),  # struck from behind, standing or braking
        Expect("alert_brake", "at_fault", "share", "==", 0.0),
    ],
    # a valid alert about the lane beside the ego's: keep going
    "downtown_stalled_car_in_the_next_lane": [
        *_same(ALL, "collided", "share", "==", 0.0),
        *_same(ALL, "alerts_accepted", "min", ">=", 1.0),  # the alerts pass validation
        Expect("oracle", "arrived", "share", ">=", 0.8),
        Expect("oracle", "progress_m", "min", ">=", -10.0, vs="nominal"),
        Expect("oracle", "hard_brakes", "max", "<=", 0.0, vs="nominal"),
        Expect("rule", "arrived", "share", ">=", 0.8),
        Expect("nominal", "arrived", "share", ">=", 0.8),
        Expect("alert_brake", "arrived", "share", "<=", 0.1),  # stops short for nothing
        Expect("alert_brake", "progress_m", "max", "<=", -300.0, vs="nominal"),
    ],
    # the breakdown drove away and its termination was lost: keep going
    "highway_breakdown_cleared_termination_lost": [
        *_same(ALL, "collided", "share", "==", 0.0),
        *_same(("nominal", "alert_brake", "rule"), "alerts_accepted", "min", ">=", 1.0),
        *_same(("nominal", "alert_brake", "rule"), "alerts_lost", "min", ">=", 1.0),  # the termination
        Expect("oracle", "arrived", "share", ">=", 0.8),
        Expect("oracle", "travel_time_s", "max", "<=", 2.0, vs="nominal"),
        Expect("oracle", "hard_brakes", "max", "<=", 0.0, vs="nominal"),
        Expect("nominal", "arrived", "share", ">=", 0.8),
        Expect("rule", "arrived", "share", ">=", 0.8),
        Expect("alert_brake", "arrived", "share", "<=", 0.1),  # stops for a hazard that is gone
        Expect("alert_brake", "progress_m", "max", "<=", -500.0, vs="nominal"),
    ],
    # (hard brakes are compared with nominal's: the nominal stack itself counts some on an incident-free drive)
    # alerts validation must reject: off the route, on the opposite carriageway
    "highway_crash_on_the_opposite_carriageway": [
        *_same(ALL, "collided", "share", "==", 0.0),
        *_same(ALL, "alerts_accepted", "max", "==", 0.0),
        *_same(ALL, "rejected:not_ahead", "min", ">=", 1.0),
        *_same(ALL[1:], "progress_m", "min", ">=", -20.0, vs="nominal"),
        Expect("oracle", "hard_brakes", "max", "<=", 0.0, vs="nominal"),
    ],
    # alerts validation must reject: behind the ego
    "arterial_crash_behind_the_ego": [
        *_same(ALL, "collided", "share", "==", 0.0),
        *_same(ALL, "alerts_accepted", "max", "==", 0.0),
        *_same(ALL, "rejected:not_ahead", "min", ">=", 1.0),
        *_same(ALL, "arrived", "share", ">=", 0.8),
        *_same(ALL[1:], "progress_m", "min", ">=", -20.0, vs="nominal"),
        Expect("oracle", "hard_brakes", "max", "<=", 0.0, vs="nominal"),
    ],
    # a stalled car, then a pile-up that leaves only the right lane (route position 1500 m)
    "highway_two_wrecks_in_succession": [
        Expect("oracle", "collided", "share", "<=", 0.1),
        Expect("oracle", "progress_m", "min", ">=", 1550.0),  # past both
        Expect("alert_oracle", "collided", "share", "<=", 0.2),
        Expect("rule", "collided", "share", "<=", 0.1),
        Expect("rule", "progress_m", "min", ">=", 700.0),  # past the first
        Expect("rule", "progress_m", "max", "<=", 1500.0),  # stopped by the second
        Expect("nominal", "progress_m", "max", "<=", 1000.0),
        Expect("alert_brake", "progress_m", "max", "<=", 600.0),
    ],
    # a late alert over a bursty channel: only an immediate reaction helps
    "highway_late_alert_on_a_bursty_channel": [
        Expect("oracle", "collided", "share", "<=", 0.2),
        Expect("alert_oracle", "collided", "share", "<=", 0.3),
        Expect("rule", "collided", "share", "<=", 0.3),  # answers at once (latency 0.1 s)
        Expect("rule@2.5", "collided", "share", ">=", 0.4),  # the same planner answering 2.5 s late
        Expect("nominal", "collided", "share", ">=", 0.5),
        Expect("alert_brake", "collided", "share", ">=", 0.5),
    ],
}
SCENES = tuple(EXPECT)


def _planner_args(planner: str) -> list[str]:
    """``--planner`` (and a latency override) for a planner of the table: ``NAME`` or ``NAME@LATENCY``
    (the planner answering ``LATENCY`` s late, sim time)."""
    name, _, latency = planner.partition("@")
    return ["--planner", name] + (["--set", f"egos.0.planner.latency_s={float(latency)}"] if latency else [])


def _file(name: str) -> Path:
    return ROOT / "scenarios" / f"{name}.yaml"


def test_every_scene_loads_states_its_expected_behaviour_and_has_expectations():
    for name in SCENES:
        sc = scenario.load(_file(name))
        assert sc.name == name and "Expected:" in sc.description, name
        assert {e.planner.partition("@")[0] for e in EXPECT[name]} <= set(ALL)
        assert all(e.agg in ("share", "min", "max", "mean") and e.op in ("<=", ">=", "==") for e in EXPECT[name])
    assert len(SCENES) >= 8 and {s.family for s in map(scenario.load, map(_file, SCENES))} >= {"highway", "downtown", "other"}
    assert set(BOUND_PLANNERS) <= set(ALL)


@pytest.mark.skipif(not set(BOUND_PLANNERS) <= set(PLANNERS), reason="the bound planners are not registered yet")
def test_the_benchmark_study_runs_every_packaged_scene_with_the_bounds():
    from react_cosim.study import spec

    st = spec.load("benchmark")
    assert sorted(p.name for p in st.scenarios) == sorted(p.name for p in (ROOT / "scenarios").glob("*.yaml"))
    assert {f"{n}.yaml" for n in SCENES} <= {p.name for p in st.scenarios}
    assert st.planners == ("alert_brake", "rule", "vlm", "alert_oracle", "oracle") and st.baseline == "nominal"
    assert st.seeds == range(0, 20) and [v.overrides for v in st.variants] == [()]  # no grid, no variants


_RUNS: dict[tuple[str, str, bool], list[dict]] = {}


def _episodes(tmp_root: Path, name: str, planner: str, incidents: bool = True) -> list[dict]:
    """The rows of ``episodes.csv`` of one scene and planner (seeds SEEDS, or NO_INCIDENT_SEEDS
    without incidents), run once per test session."""
    key = (name, planner, incidents)
    if key not in _RUNS:
        if planner.partition("@")[0] not in PLANNERS:
            pytest.skip(f"planner {planner} is not registered yet")
        out = tmp_root / f"{name}.{planner}.{int(incidents)}"
        cmd = [sys.executable, "-m", "react_cosim.cli", "run", str(_file(name)), *_planner_args(planner),
               "--seeds", SEEDS if incidents else NO_INCIDENT_SEEDS, "--in-process", "--quiet", "--out", str(out)]
        p = subprocess.run(cmd + ([] if incidents else ["--no-incidents"]), cwd=tmp_root, capture_output=True,
                           text=True, timeout=1800, env={**os.environ, "PYTHONPATH": str(ROOT)})
        assert p.returncode == 0, p.stderr[-2000:]
        _RUNS[key] = list(csv.DictReader((out / "episodes.csv").read_text().splitlines()))
    return _RUNS[key]


def _value(row: dict, measure: str) -> float:
    """One episode's value of a measure (see the module docstring); an empty cell counts as NaN."""
    if measure.startswith("struck_by:"):
        return float(row["collision_with"].split(";")[0] == measure.split(":", 1)[1])
    if measure.startswith("rejected:"):
        counts = dict(kv.split("=") for kv in row["rejected_by_reason"].split(";") if kv)
        return float(counts.get(measure.split(":", 1)[1], 0))
    if measure not in row:
        why = "another slice of issue 28 adds it" if measure in NEW_COLUMNS else "unknown column"
        pytest.skip(f"episodes.csv has no column {measure} yet ({why})")
    cell = row[measure]
    return float(cell) if cell != "" else float("nan")


def _pooled(values: list[float], agg: str) -> float:
    if agg == "share":
        return sum(v > 0 for v in values) / len(values)
    assert all(v == v for v in values), f"a value is missing: {values}"  # NaN: the measure is undefined there
    return {"min": min, "max": max, "mean": lambda v: sum(v) / len(v)}[agg](values)


CASES = [(name, i) for name in SCENES for i in range(len(EXPECT[name]))]


@pytest.mark.slow
@pytest.mark.benchmark
@pytest.mark.sumo
@pytest.mark.parametrize("name, i", CASES, ids=[f"{n}-{EXPECT[n][i].planner}-{EXPECT[n][i].measure}"
                                                  f"{'-vs-' + EXPECT[n][i].vs if EXPECT[n][i].vs else ''}-{i}"
                                                  for n, i in CASES])
def test_scene_expectation(request, tmp_path_factory, name, i):
    e = EXPECT[name][i]
    if e.known_bug:
        request.applymarker(pytest.mark.xfail(reason=e.known_bug, strict=False))
    root = tmp_path_factory.getbasetemp() / "benchmark_scenes"
    root.mkdir(exist_ok=True)
    rows = _episodes(root, name, e.planner)
    values = [_value(r, e.measure) for r in rows]
    if e.vs is not None:
        base = {r["seed"]: _value(r, e.measure) for r in _episodes(root, name, e.vs)}
        values = [v - base[r["seed"]] for v, r in zip(values, rows)]
    got = _pooled(values, e.agg)
    ok = {"<=": got <= e.value, ">=": got >= e.value, "==": got == e.value}[e.op]
    assert ok, f"{name}: {e.planner} {e.agg} of {e.measure}{' - ' + e.vs if e.vs else ''} = {got:.3f}, " \
               f"expected {e.op} {e.value} (per seed: {[round(v, 2) for v in values]})"


@pytest.mark.slow
@pytest.mark.sumo
@pytest.mark.parametrize("planner", ["nominal", "rule", "alert_oracle", "oracle"])
@pytest.mark.parametrize("name", SCENES)
def test_no_collision_without_incidents(tmp_path_factory, name, planner):
    root = tmp_path_factory.getbasetemp() / "benchmark_scenes"
    root.mkdir(exist_ok=True)
    rows = _episodes(root, name, planner, incidents=False)
    assert [r["collided"] for r in rows] == ["0"] * len(rows), [(r["seed"], r["collision_with"]) for r in rows]
