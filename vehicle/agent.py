"""One ego for one episode: alert validation (``v2x``) then the planner. No I/O."""
from __future__ import annotations

import numpy as np

from react_cosim import messages

from .planners import make_planner
from .v2x import AlertValidator, RoutePosition, ValidationSettings


class EgoAgent:
    """One ego for one episode: validates the alerts in each sensor message, then plans."""

    def __init__(self, episode_msg: dict):
        self.ego_id = episode_msg["ego_id"]
        self.seed = episode_msg["seed"]
        self.planner = make_planner(episode_msg)
        v = episode_msg["v2x"]
        self.alerts = AlertValidator(episode_msg["trusted_keys"], RoutePosition(episode_msg["route"]),
                                     ValidationSettings(max_age_s=float(v["max_age_s"]), delta_t_s=float(v["delta_t_s"]),
                                                        lookahead_m=float(v["lookahead_m"])))

    def sensor_reply(self, sensor: dict) -> dict:
        """The ``plan`` message answering one ``sensor`` message."""
        t = float(sensor["t_s"])
        ego = sensor["ego"]
        path = np.asarray(sensor["path"], dtype=float).reshape(-1, 2)
        for payload in sensor["alerts"]:
            self.alerts.ingest(payload, t, (ego["x_m"], ego["y_m"]), float(sensor["route_pos_m"]),
                               int(sensor["route_index"]), path)
        self.alerts.expire(t)
        wps = self.planner.plan(sensor)
        return messages.make("plan", ego_id=self.ego_id, seed=self.seed, step=sensor["step"], waypoints=wps,
                             v2x=self.alerts.stats())
