"""Replay one episode of a run folder (``react-cosim replay DIR --seed N``): the inputs read and
checked by ``sim.replay``, the episode composed like any other (``compose.compose_episode``) on
the null link, its egos driven by the recorded commands, its collisions compared with the run's."""
from __future__ import annotations

from pathlib import Path

from react_cosim.orchestrate.compose import Configuration, compose_episode
from react_cosim.orchestrate.links import NullLink
from react_cosim.sim import replay as replay_inputs
from react_cosim.sim.host import Episode
from react_cosim.sim.outputs import ReplayError
from react_cosim.sim.replay import Replay, ReplayInputs
from react_cosim.sim.staging import EpisodeOptions, EpisodePlace

__all__ = ["Replay", "ReplayError", "prepare", "replay"]


def prepare(run_dir: Path, seed: int, gui: bool = False, progress=None) -> tuple[Episode, ReplayInputs]:
    """The replay episode of ``seed`` and what the run recorded (ReplayError with the file named)."""
    inputs = replay_inputs.read(Path(run_dir), seed)
    config = Configuration.of(inputs.scenario, inputs.planners, inputs.incidents, models=inputs.models)
    place = EpisodePlace(routes_file=inputs.routes, replay=inputs.commands)
    return compose_episode(config, seed, NullLink(), options=EpisodeOptions(gui=gui), place=place,
                           progress=progress), inputs


def replay(run_dir: Path, seed: int, gui: bool = False, progress=None) -> Replay:
    """Rerun ``seed`` of the run in ``run_dir`` from its kept files and compare the collisions."""
    ep, inputs = prepare(run_dir, seed, gui, progress)
    try:
        result = ep.run()
    except ReplayError:
        raise
    except Exception as exc:  # SUMO refusing a recorded command, for one
        raise ReplayError(f"the replay of seed {seed} stopped: {' '.join(str(exc).split())[:300] or type(exc).__name__}") from None
    return replay_inputs.outcome(inputs, result)
