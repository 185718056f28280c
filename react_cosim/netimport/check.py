"""The incident-free check of a generated scenario (``react-cosim new-scenario --check N``): its
background demand and the nominal stack on seeds 0..N-1 with the incidents off, in-process. A
scenario passes when no ego collides and no background vehicle is stuck at the end (standing 60 s
or more: a gridlocked junction; randomTrips demand only). SUMO's teleports are off in every run
(``--time-to-teleport -1``), so a gridlock shows as stuck vehicles, never as vehicles jumping away.

``incident_episode`` runs one calibration episode with the incident on for ``new-scenario
--check-incident`` (``react_cosim.netimport.calibrate`` decides what to do with the outcomes).
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass


@dataclass(frozen=True)
class CheckResult:
    """Per seed: whether the ego collided, arrived, and how many background vehicles were stuck (None: not counted)."""

    seeds: int
    collisions: list[int]
    not_arrived: list[int]
    stuck: dict[int, int]

    def ok(self) -> bool:
        """No collision and nothing stuck."""
        return not self.collisions and not any(self.stuck.values())

    def lines(self) -> list[str]:
        """What the check found, for the terminal."""
        out = [f"check: {self.seeds} incident-free episodes (seeds 0:{self.seeds}, nominal stack): "
               f"{len(self.collisions)} with a collision, {len(self.not_arrived)} with the ego not arrived"]
        if self.stuck:
            out.append(f"check: background vehicles stuck at the end (60 s or more standing): "
                       f"{sum(self.stuck.values())} in all, most {max(self.stuck.values())} in one episode")
        return out


def incident_free(scenario_file, seeds: int) -> CheckResult:
    """Run the check on ``scenario_file`` (nominal stack, incidents off, seeds 0..seeds-1)."""
    from react_cosim.orchestrate.compose import compose_episode, configure  # noqa: PLC0415 - the sim, only when a check runs
    from react_cosim.orchestrate.links import InProcessLink  # noqa: PLC0415
    from react_cosim.scenario import load  # noqa: PLC0415
    from react_cosim.sim import setup  # noqa: PLC0415

    sc = load(scenario_file)
    config = configure(sc, "nominal", incidents=False)
    collisions, not_arrived, stuck = [], [], {}
    for seed in range(seeds):
        res = compose_episode(config, seed, InProcessLink(setup.credentials(sc, "check"))).run()
        if any(e.collided for e in res.egos):
            collisions.append(seed)
        if not all(e.arrived for e in res.egos):
            not_arrived.append(seed)
        if res.stuck_vehicles is not None:
            stuck[seed] = res.stuck_vehicles
    return CheckResult(seeds, collisions, not_arrived, stuck)


@dataclass(frozen=True)
class IncidentOutcome:
    """One calibration episode of the nominal stack with the incident on: whether the incident
    triggered, whether an ego collided, and the closest the egos came to the hazard (m; inf: never
    near one)."""

    triggered: bool
    collided: bool
    hazard_clearance_m: float


def incident_episode(scenario_file, seed: int, cut_s: float | None = None) -> IncidentOutcome:
    """Run ``scenario_file`` once (nominal stack, incidents on, episode seed ``seed``), in-process;
    ``cut_s``: end the episode after this much sim time (s) when the scenario runs longer (the
    incident is over by then: the check needs no more of it). Deterministic for a seed."""
    from react_cosim.orchestrate.compose import compose_episode, configure  # noqa: PLC0415 - the sim, only when a check runs
    from react_cosim.orchestrate.links import InProcessLink  # noqa: PLC0415
    from react_cosim.scenario import load  # noqa: PLC0415
    from react_cosim.sim import setup  # noqa: PLC0415

    sc = load(scenario_file)
    if cut_s is not None and cut_s < sc.duration_s:
        sc = dataclasses.replace(sc, duration_s=float(cut_s))
    res = compose_episode(configure(sc, "nominal"), seed, InProcessLink(setup.credentials(sc, "check"))).run()
    if res.status != "ok":
        raise RuntimeError(f"{scenario_file}: the calibration episode of seed {seed} failed: {res.message}")
    triggered = any("triggered" in text for _, text in res.log)
    return IncidentOutcome(triggered=triggered, collided=any(e.collided for e in res.egos),
                           hazard_clearance_m=min((e.closest_hazard_m for e in res.egos), default=float("inf")))
