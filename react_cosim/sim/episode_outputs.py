"""What one episode writes into its folder as it runs (sim process): the command log of the egos
(``commands.csv``, for a replay) and the per-step trace (``trace.csv.gz``), then SUMO's outputs
finished (``fcd.csv``). None of it changes a result (``sim.outputs`` has the file formats)."""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from react_cosim.sim.adapter import Snapshot
from react_cosim.sim.outputs import CommandLog, OutputOptions, TraceWriter, finish_sumo_outputs
from react_cosim.wire import messages
from react_cosim.world import geometry

TRACE_LEADER_LOOKAHEAD_M = 200.0


class EpisodeOutputs:
    """The command log and trace of one episode (each None when not asked for), and the last
    command per ego (its speed in m/s and the lane asked for), for the trace."""

    def __init__(self, options: OutputOptions, folder: Path | None):
        if options.any() and folder is None:
            raise ValueError("episode outputs need the episode's folder")
        self.options, self.folder = options, folder
        self.commands = CommandLog() if options.keep_replay else None
        self.trace = TraceWriter() if options.trace else None
        self._last_drive: dict[str, tuple[float, int | None]] = {}
        self._last_stats: dict[str, tuple[dict, int]] = {}

    def command(self, step: int, ego_id: str, command: str, *args) -> None:
        """Log a command given to an ego at ``step`` (when replay files are kept)."""
        if self.commands is not None:
            self.commands.add(step, ego_id, command, *args)

    def drove(self, ego_id: str, v_cmd_mps: float, lane_to: int | None) -> None:
        """The ego's last speed command (m/s) and the lane index it was asked to change to (or None)."""
        self._last_drive[ego_id] = (v_cmd_mps, lane_to)

    def trace_step(self, t_s: float, replies: dict, outgoing: dict, index: dict, snap: Snapshot, sim, crash,
                   observer) -> None:
        """One ``trace.csv.gz`` row per ego answered this step (``outputs.TRACE_FIELDS``)."""
        if self.trace is None:
            return
        for (role, e), reply in replies.items():
            if role == "ego":
                self.trace.add(self._row(t_s, e, reply, outgoing[(role, e)], index, snap, sim, crash, observer))

    def _row(self, t_s: float, e: str, reply: messages.Plan, sensor: messages.Sensor, index: dict, snap: Snapshot,
             sim, crash, observer) -> dict:
        """The trace row of ego ``e`` at ``t_s`` from its sensor message and its reply."""
        ego = sensor.ego
        v2x, react = reply.v2x, reply.react
        before, calls_before = self._last_stats.get(e, ({}, 0))
        prev_clipped = before.get("clipped", 0)
        rejected_new = {k: n - before.get("rejected", {}).get(k, 0) for k, n in v2x["rejected"].items()}
        self._last_stats[e] = ({"clipped": react["clipped"], "rejected": dict(v2x["rejected"])}, react["calls"])
        leader = sim.leader(e, TRACE_LEADER_LOOKAHEAD_M)
        hazard = nearest_hazard(e, index, snap, float(sensor.route_pos_m), sim, crash, observer)
        v_cmd, lane_to = self._last_drive.get(e, (None, None))
        return {
            "t_s": t_s, "ego_id": e, "x_m": ego["x_m"], "y_m": ego["y_m"], "speed_mps": ego["speed_mps"],
            "accel_mps2": ego["accel_mps2"], "lane_id": ego["lane_id"], "route_pos_m": sensor.route_pos_m,
            "leader_id": leader[0] if leader else None, "leader_gap_m": round(leader[1], 3) if leader else None,
            **hazard, "alerts_received": len(sensor.alerts), "alerts_accepted_total": v2x["accepted"],
            "alerts_rejected_new": ";".join(f"{k}:{n}" for k, n in sorted(rejected_new.items()) if n > 0),
            "hazards_known": v2x["active"], "react_active": int(bool(reply.fused)),
            "react_queries_total": react["calls"], "rtf_clipped": int(react["clipped"] > prev_clipped),
            "planner_latency_s": react["latency_s"], "v_cmd_mps": None if v_cmd is None else round(v_cmd, 4),
            "lane_change_to": lane_to,
            "residuals_dxy": " ".join(f"{dx}:{dy}" for dx, dy in react["applied_dxy"])}

    def write(self) -> None:
        """Write the command log and the trace (also after a failure: what there is), and finish
        SUMO's outputs; a file that cannot be written is reported, never raised over the
        episode's own outcome."""
        if self.folder is None:  # no outputs asked for: nothing to write
            return
        for log, name in ((self.commands, "commands.csv"), (self.trace, "trace.csv.gz")):
            if log is None:
                continue
            try:
                log.write(self.folder / name)
            except OSError as exc:
                print(f"could not write {self.folder / name}: {exc.strerror or exc}", file=sys.stderr)
        try:
            finish_sumo_outputs(self.folder, self.options.sumo)  # fcd.csv beside SUMO's fcd.xml
        except (OSError, ValueError) as exc:
            print(f"could not write {self.folder}/fcd.csv: {exc}", file=sys.stderr)


def nearest_hazard(ego_id: str, index: dict, snap: Snapshot, route_pos_m: float, sim, crash, observer) -> dict:
    """The triggered incident vehicle nearest the ego: its id, footprint gap (m) and, when it
    stands on a normal edge of the ego's route, how far ahead along the route (front bumpers, m)."""
    rows = [(v, index[v]) for v in crash.wreck_release_s if v in index and v != ego_id]
    if not rows:
        return {}
    gaps = geometry.box_clearance(snap.boxes[index[ego_id]], snap.boxes[[j for _, j in rows]])
    k = int(np.argmin(gaps))
    vid = rows[k][0]
    out = {"hazard_id": vid, "hazard_clearance_m": round(float(gaps[k]), 3)}
    edge = sim.road_id(vid)
    for e, offset_m in observer.route_offsets[ego_id]:
        if e == edge:
            out["hazard_ahead_m"] = round(offset_m + sim.lane_pos_m(vid) - route_pos_m, 3)
            break
    return out
