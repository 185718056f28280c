"""The only module that imports libsumo (or, for ``--gui``, traci with sumo-gui).

``SumoSim`` starts one simulation in this process with the options the co-simulation relies on
(DESIGN.md section 6): collisions are reported but not resolved (``--collision.action warn``),
junction collisions are checked, a gap below minGap is not a crash (mingap factor 0), vehicles are
never teleported away (``--time-to-teleport -1``) and the random seed is explicit.
``api`` exposes the TraCI-style domains (``vehicle``, ``simulation``, ``lane``, ...).
"""
from __future__ import annotations

import functools
from pathlib import Path


def sumo_options(net: Path, step_length_s: float, seed: int, additional: list[Path] | None = None,
                 routes: Path | None = None) -> list[str]:
    """Command-line options for one episode (without the binary name).

    Vehicles added at run time (the crash engine's wrecks) skip insertion checks, so that a wreck
    appears exactly where the scenario puts it; vehicles from the route file keep every check
    (they set ``insertionChecks="all"`` themselves).
    """
    opts = ["-n", str(net), "--step-length", repr(float(step_length_s)), "--seed", str(int(seed)),
            "--collision.action", "warn", "--collision.check-junctions", "true",
            "--collision.mingap-factor", "0", "--time-to-teleport", "-1",
            "--no-step-log", "true", "--no-warnings", "true", "--duration-log.disable", "true",
            "--insertion-checks", "none", "--begin", "0"]
    if routes:
        opts += ["-r", str(routes)]
    if additional:
        opts += ["--additional-files", ",".join(str(p) for p in additional)]
    return opts


class SumoSim:
    """One running SUMO instance. ``gui=True`` opens sumo-gui through traci instead of libsumo."""

    def __init__(self, options: list[str], gui: bool = False):
        self.gui = gui
        if gui:
            import traci  # noqa: PLC0415 - only for the GUI path
            import sumolib  # noqa: PLC0415

            self.api = traci
            traci.start([sumolib.checkBinary("sumo-gui"), "--start", "true", "--quit-on-end", "true", *options])
        else:
            import libsumo  # noqa: PLC0415

            self.api = libsumo
            libsumo.start(["sumo", *options])
        self._closed = False

    @functools.lru_cache(maxsize=4096)
    def lane_shape(self, lane_id: str) -> tuple:
        """Centre line of a lane as a tuple of (x, y) points (cached: lanes do not move)."""
        return tuple(self.api.lane.getShape(lane_id))

    @functools.lru_cache(maxsize=4096)
    def lane_max_speed(self, lane_id: str) -> float:
        return float(self.api.lane.getMaxSpeed(lane_id))

    @functools.lru_cache(maxsize=4096)
    def lane_length(self, lane_id: str) -> float:
        return float(self.api.lane.getLength(lane_id))

    @functools.lru_cache(maxsize=4096)
    def internal_successor(self, lane_id: str) -> tuple:
        """For a junction-internal lane, its link to the next normal lane (as a getNextLinks row)."""
        for link in self.api.lane.getLinks(lane_id):
            return (link[0], link[1], link[2], link[3], "", link[5], link[6], 0.0)
        return ()

    def next_links(self, vid: str, lane_id: str, n: int = 3) -> list:
        """The vehicle's next links, starting with the exit of the junction it is in, if any
        (TraCI's getNextLinks skips it)."""
        links = list(self.api.vehicle.getNextLinks(vid))
        if lane_id.startswith(":"):
            succ = self.internal_successor(lane_id)
            if succ and (not links or links[0][0] != succ[0]):
                links.insert(0, succ)
        return links[:n]

    def close(self) -> None:
        if not self._closed:
            self._closed = True
            try:
                self.api.close()
            except Exception:
                pass
            self.lane_shape.cache_clear()
            self.lane_max_speed.cache_clear()
            self.lane_length.cache_clear()
            self.internal_successor.cache_clear()


INVALID_DOUBLE = -1073741824.0  # libsumo's INVALID_DOUBLE_VALUE
