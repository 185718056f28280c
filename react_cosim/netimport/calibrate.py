"""``react-cosim new-scenario --check-incident N``: is the generated incident dangerous for the
nominal stack? Pure: the episodes are run by a function handed in (``check.incident_episode`` in
the CLI, a fake in the tests).

The loop tries the stagings of ``generate.STAGINGS`` in order (the scene as generated first, then
ever closer following) on the calibration seeds ``FIRST_SEED``, ``FIRST_SEED + 1``, ... (never an
evaluation seed below 100000), and keeps the first staging whose nominal ego collides in at least
``TARGET_SHARE`` of them. A staging is decided as soon as its count is: once it has enough
collisions, or once the seeds left cannot bring it there. The decision depends on the seeds'
outcomes only (no wall clock); the work is bounded by ``len(STAGINGS) * N`` episodes, each cut
to a bounded number of steps by the caller.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Protocol, Sequence

FIRST_SEED = 100000      # calibration seeds: 100000 and up (evaluation uses the seeds below)
TARGET_SHARE = 0.8       # a staging is kept when its nominal ego collides in this share of the seeds: well above
                         # the 30% an evaluation asks for, since 10 seeds estimate a share only to about +-15%
MAX_SEEDS = 50


class Outcome(Protocol):
    """What one calibration episode says (``check.IncidentOutcome``)."""

    triggered: bool
    collided: bool
    hazard_clearance_m: float


@dataclass(frozen=True)
class Trial:
    """One staging on the calibration seeds: its index in the stagings, the seeds run (in order),
    how many triggered their incident, how many collided, and the closest approach to the hazard
    (m) in each episode that did not collide (inf where the ego never came near one)."""

    staging: int
    seeds: tuple[int, ...]
    triggered: int
    collided: int
    clearances_m: tuple[float, ...]

    def passed(self, need: int) -> bool:
        """Whether enough of its seeds collided."""
        return self.collided >= need


@dataclass(frozen=True)
class Calibration:
    """The calibration: the seeds asked for, the collisions needed, every staging tried, and the
    staging chosen (None: the hidden crash is survivable in every staging)."""

    seeds: int
    need: int
    trials: tuple[Trial, ...]
    chosen: int | None

    @property
    def best(self) -> Trial:
        """The trial with the most collisions (the first of equals)."""
        return max(self.trials, key=lambda t: (t.collided, -t.staging))


def collisions_needed(seeds: int) -> int:
    """How many of ``seeds`` calibration episodes must collide for a staging to be kept."""
    return max(1, math.ceil(TARGET_SHARE * seeds - 1e-9))


def seed_range(seeds: int) -> str:
    """The calibration seeds as a half-open range, ``100000:100010``."""
    return f"{FIRST_SEED}:{FIRST_SEED + seeds}"


def try_staging(run: Callable[[int, int], Outcome], staging: int, seeds: int, need: int) -> Trial:
    """Run staging ``staging`` on the calibration seeds until its outcome is decided."""
    done, triggered, collided, clear = [], 0, 0, []
    for k in range(seeds):
        seed = FIRST_SEED + k
        out = run(staging, seed)
        done.append(seed)
        triggered += int(out.triggered)
        if out.collided:
            collided += 1
        else:
            clear.append(float(out.hazard_clearance_m))
        if collided >= need or collided + (seeds - k - 1) < need:
            break
    return Trial(staging, tuple(done), triggered, collided, tuple(clear))


def calibrate(run: Callable[[int, int], Outcome], seeds: int, stagings: int,
              progress: Callable[[Trial, int], None] | None = None) -> Calibration:
    """Try stagings ``0 .. stagings - 1`` in order with ``run(staging, seed)``; keep the first that
    collides often enough. ``progress(trial, need)`` is told of each staging when it is decided."""
    if not 1 <= seeds <= MAX_SEEDS:
        raise ValueError(f"--check-incident {seeds}: expected 0 to {MAX_SEEDS} seeds")
    need = collisions_needed(seeds)
    trials = []
    for staging in range(stagings):
        trial = try_staging(run, staging, seeds, need)
        trials.append(trial)
        if progress is not None:
            progress(trial, need)
        if trial.passed(need):
            return Calibration(seeds, need, tuple(trials), staging)
    return Calibration(seeds, need, tuple(trials), None)


def mean_finite(values: Sequence[float]) -> float | None:
    """The mean of the finite values, None without any."""
    finite = [v for v in values if math.isfinite(v)]
    return sum(finite) / len(finite) if finite else None


def trial_line(trial: Trial, need: int, change: str) -> str:
    """One progress line for the terminal."""
    short = mean_finite(trial.clearances_m)
    stops = f", the others stopped {short:.1f} m short on average" if short is not None else ""
    verdict = "kept" if trial.passed(need) else "too few"
    return (f"check-incident: staging {trial.staging + 1} ({change}): {trial.collided} of {len(trial.seeds)} "
            f"calibration episodes collided{stops} (need {need}): {verdict}")


def file_comments(cal: Calibration, change: str) -> tuple[str, ...]:
    """Comment lines for the written scenario: which staging was kept and what it changed."""
    kept = cal.trials[-1]
    lines = [f"Incident check (--check-incident {cal.seeds}): the nominal stack collided in {kept.collided} of "
             f"{len(kept.seeds)} calibration episodes",
             f"(seeds {FIRST_SEED}:{FIRST_SEED + len(kept.seeds)}; {cal.need} needed, evaluation seeds are below "
             f"{FIRST_SEED})."]
    if cal.chosen:
        lines += ["It survived the scene as first generated too often, so the staging was changed:", f"{change}."]
    return tuple(lines)


def refusal(cal: Calibration, speed_limit_mps: float, incident: str = "the hidden crash") -> str:
    """Why the scene is survivable, in one line, with what to do about it (``incident``: what it is, in words)."""
    best = cal.best
    short = mean_finite(best.clearances_m)
    why = (f"the ego stopped {short:.1f} m short of the wreck on average" if short is not None
           else "the ego never came near the wreck")
    untriggered = sum(len(t.seeds) - t.triggered for t in cal.trials)
    extra = (f"; the incident did not trigger in {untriggered} episode{'s' if untriggered != 1 else ''}"
             if untriggered else "")
    return (f"{incident} is survivable for the nominal stack here: at best {best.collided} of "
            f"{len(best.seeds)} calibration episodes collided (seeds {seed_range(cal.seeds)}, {cal.need} of "
            f"{cal.seeds} needed, {len(cal.trials)} stagings tried), {why} at {speed_limit_mps * 3.6:.0f} km/h "
            f"(the first edge's limit){extra}. Choose a faster road (--route or another --seed), or write it "
            "anyway with --check-incident 0")
