"""One ego for one episode: alert validation (``v2x``), the nominal stack, and (for REACT
planners) data structuring, backend query with simulated latency, and RTF. No I/O except the
optional ``--dump-bev`` files.

REACT runs only while a valid hazard lies ahead on the route; otherwise the nominal plan is sent
unchanged. A privileged bound (``oracle``, ``alert_oracle``: ``react.bound``) is queried every step,
alert or not, with the sensor message's ``privileged`` observation and zero latency. A backend's
answer computed from step k takes effect at step k + latency / step length (until then the
previous answer, or the nominal plan, is driven); a query whose wall time exceeds that latency
counts as a deadline miss.
"""
from __future__ import annotations

import sys
import time
from collections import deque
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from react_cosim.scenario.settings import BOUND_PLANNERS, LABEL_PLANNERS, PlannerSettings
from react_cosim.vehicle import planners
from react_cosim.vehicle.react import backends as react
from react_cosim.vehicle.react import bound, prompt, rtf
from react_cosim.vehicle.v2x import AlertValidator, RoutePosition
from react_cosim.wire import messages, rows
from react_cosim.wire.auth import Credentials
from react_cosim.wire.messages import Sensor

if TYPE_CHECKING:  # opencv is imported only when a BEV is drawn
    from react_cosim.vehicle.react.bev import BevConfig, RoadRaster

BEV_HISTORY_S = 1.0


class EgoAgent:
    """Validates the alerts in each sensor message, then plans (see module docstring)."""

    def __init__(self, episode_msg: messages.EgoEpisode, creds: Credentials):
        self.msg = episode_msg
        self.ego_id = episode_msg.ego_id
        self.seed = episode_msg.seed
        self.dt = float(episode_msg.step_length_s)
        self.settings: PlannerSettings = episode_msg.planner
        self.planner = planners.make_stack(episode_msg, self.settings)
        self.backend = planners.make_backend(self.settings)
        latency = self.settings.latency_s
        self.bound = self.settings.name in BOUND_PLANNERS  # a privileged bound: zero latency, every step (never a plug-in)
        self._known_incidents: set[str] = set()  # alert_oracle: the incidents its accepted alerts told of
        self.latency_s = 0.0 if self.bound else float(self.backend.latency_s if latency is None and self.backend else (latency or 0.0))
        self.delay_steps = int(round(self.latency_s / self.dt))
        self.alerts = AlertValidator(creds.trusted_keys, RoutePosition(episode_msg.route),
                                     episode_msg.v2x)
        self.history = react.History()
        self.pending: deque = deque()
        self.current = None
        self.fused = False
        self.stats = {"calls": 0, "active_steps": 0, "deadline_misses": 0, "wall_ms_sum": 0.0, "wall_ms_max": 0.0,
                      "clipped": 0, "format_failures": 0, "answers_without_reasoning": 0, "wall_ms_new": [], "latency_s": self.latency_s,
                      "applied_dxy": []}
        self.dump_dir = episode_msg.dump_dir
        self.dump_every = max(1, int(episode_msg.dump_every))
        self.recorder, self.labeler = self._recording(episode_msg)
        video = episode_msg.video
        self.video = None
        if video:
            from react_cosim.vehicle.watch import EpisodeVideo  # noqa: PLC0415

            self.video = EpisodeVideo(video["path"], video["format"], 1.0 / self.dt)
        self.needs_bev = bool(self.dump_dir or self.video or self.recorder
                              or (self.backend is not None and self.backend.needs_bev))
        self._pair = None          # this step's BEV pair, once rendered
        self._query = None         # this step's REACT query (context, answer), for the dumps
        self._last_view: tuple[np.ndarray, Sensor] | None = None  # the video's last frame, held on a collision
        self._seen: deque = deque()
        self._bev_cfg: BevConfig | None = None
        self._road: RoadRaster | None = None

    def _recording(self, episode_msg: messages.EgoEpisode):
        """The training-sample recorder and, when another planner labels the samples (DAgger-style
        data), that planner's backend; (None, None) without recording."""
        if episode_msg.record is None or self.backend is None:
            return None, None
        from react_cosim.vehicle.recorder import Recorder  # noqa: PLC0415

        record = episode_msg.record
        labeler = None
        if record.label and record.label != self.settings.name:
            if record.label not in LABEL_PLANNERS:
                raise ValueError(f"record label planner '{record.label}': expected one of {', '.join(LABEL_PLANNERS)}")
            labeler = planners.make_backend(replace(self.settings, name=record.label))
        return Recorder(episode_msg, record), labeler

    def reply(self, msg: messages.Sensor) -> messages.Plan:
        """The participant interface: the reply to one per-step message (a ``sensor`` message)."""
        return self.sensor_reply(msg)

    def sensor_reply(self, sensor: messages.Sensor) -> messages.Plan:
        """The ``plan`` message answering one ``sensor`` message."""
        t = float(sensor.t_s)
        ego = sensor.ego
        path = np.asarray(sensor.path, dtype=float).reshape(-1, 2)
        route_pos, route_index = float(sensor.route_pos_m), int(sensor.route_index)
        box = (ego["x_m"], ego["y_m"], ego["yaw_rad"], ego["length_m"], ego["width_m"])
        for payload in sensor.alerts:
            self.alerts.ingest(payload, t, (ego["x_m"], ego["y_m"]), route_pos, route_index, path, box)
        self.alerts.expire(t)
        self.history.add(t, ego["x_m"], ego["y_m"], ego["yaw_rad"], ego["speed_mps"])
        if self.needs_bev:
            self._remember(sensor)
        nominal = self.planner.plan(sensor)
        wps = nominal
        self.fused = False
        self._pair = self._query = None
        self.stats["wall_ms_new"] = []
        self.stats["applied_dxy"] = []
        if self.backend is not None:
            wps = self._react(sensor, nominal, path, route_pos, route_index)
        if self.dump_dir is not None or self.video is not None:
            try:
                self._watch(sensor, nominal, wps)
            except Exception as exc:  # an output for people must never fail the episode: warn once, stop it
                print(f"ego {self.ego_id}: BEV dumps and video switched off for this episode: "
                      f"{' '.join(str(exc).split())[:200] or type(exc).__name__}", file=sys.stderr, flush=True)
                self.dump_dir = None
                self._close_video()
        return messages.Plan(ego_id=self.ego_id, seed=self.seed, step=sensor.step, waypoints=wps,
                             fused=self.fused, v2x=self.alerts.stats(), react=dict(self.stats))

    def _react(self, sensor, nominal, path, route_pos, route_index):
        t = float(sensor.t_s)
        ego = sensor.ego
        hazards = self.alerts.hazards_ahead(route_pos, route_index, path)  # ahead_m once per step
        if not hazards and not self.bound:
            self.pending.clear()
            self.current = None
            return nominal
        self.stats["active_steps"] += int(bool(hazards))
        w0 = time.perf_counter()
        times = rtf.residual_times(t)
        pts = rtf.nominal_points(nominal, t, (ego["x_m"], ego["y_m"]), times)
        ctx = react.build_context(sensor, hazards, self.history, pts, times)
        drv = self.msg.driver
        width_m = float(ego.get("lane_width_m", 3.2))
        left, right = int(ego.get("lanes_left", 0)), int(ego.get("lanes_right", 0))
        st = self._query_state(sensor, hazards, path, width_m, left, right)
        pair = self._bev_pair(sensor) if self.needs_bev else None
        self._pair = pair
        st.bev_pair = pair
        dw = self.backend.residuals(ctx, st)
        wall_ms = (time.perf_counter() - w0) * 1e3
        self.stats["format_failures"] = int(self.backend.format_failures)
        self.stats["answers_without_reasoning"] = int(getattr(self.backend, "answers_without_reasoning", 0))
        self.stats["wall_ms_new"] = [round(wall_ms, 3)]
        self.stats["calls"] += 1
        self.stats["wall_ms_sum"] = round(self.stats["wall_ms_sum"] + wall_ms, 3)
        self.stats["wall_ms_max"] = round(max(self.stats["wall_ms_max"], wall_ms), 3)
        if self.latency_s > 0 and wall_ms > self.latency_s * 1e3:
            self.stats["deadline_misses"] += 1
        step = int(sensor.step)
        self.pending.append((step + self.delay_steps, dw))
        while self.pending and self.pending[0][0] <= step:
            self.current = self.pending.popleft()[1]
        self._query = (ctx, dw)
        if self.recorder is not None and self.recorder.due():
            if self.labeler is None:
                self.recorder.add(sensor, ctx, pair, self.backend, dw)
            else:  # the reference answers only the frames that are recorded
                self.recorder.add(sensor, ctx, pair, self.labeler, self.labeler.residuals(ctx, st), driver=self.backend.name)
        if self.current is None:
            return nominal
        lim = rtf.Limits(max_accel_mps2=self.settings.max_accel_mps2,
                         brake_limit_mps2=float(drv["brake_limit_mps2"]),
                         max_lateral_m=(width_m if right > 0 else 0.0, width_m if left > 0 else 0.0))
        rows, clipped = rtf.fuse(nominal, self.current, t, (ego["x_m"], ego["y_m"]), float(ego["yaw_rad"]),
                                 float(ego["speed_mps"]), path, 0.5 * float(ego["length_m"]), lim, self.dt)
        self.stats["clipped"] += int(clipped)
        self.stats["applied_dxy"] = [[round(float(dx), 3), round(float(dy), 3)] for dx, dy in self.current]
        self.fused = True
        return rows

    def _query_state(self, sensor: Sensor, hazards: list, path: np.ndarray, width_m: float, left: int,
                     right: int) -> react.QueryState:
        """What the backend sees besides the context: the nearest valid hazard (none for a bound
        queried without an alert) and, for a privileged bound, the ground truth."""
        ego = sensor.ego
        nearest = min(hazards, key=lambda h: h[1]) if hazards else None
        hazard_xy = (nearest[0]["event_x_m"], nearest[0]["event_y_m"]) if nearest else (ego["x_m"], ego["y_m"])
        ahead_m = float(nearest[1]) if nearest else float("inf")
        lanes = react.lane_view(path, hazard_xy, ahead_m, sensor.visible, width_m, left, right,
                                float(self.msg.sensing_range_m))
        box = (float(ego["x_m"]), float(ego["y_m"]), float(ego["yaw_rad"]), float(ego["length_m"]), float(ego["width_m"]))
        return react.QueryState(speed_mps=float(ego["speed_mps"]), hazard_ahead_m=ahead_m,
                                brake_limit_mps2=float(self.msg.driver["brake_limit_mps2"]),
                                t_h_s=float(nearest[0]["t_h_s"]) if nearest else 0.0, lanes=lanes,
                                privileged=self._privileged(sensor), ego_box=box if self.bound else None)

    def _privileged(self, sensor: Sensor) -> dict | None:
        """The ground truth a bound may use: all of it for ``oracle``; for ``alert_oracle`` the
        incidents its accepted alerts told of (``bound.known_part``); None for any other planner."""
        if not self.bound or sensor.privileged is None:
            return None
        if self.settings.name == "oracle":
            return sensor.privileged
        events = [(float(b["event_x_m"]), float(b["event_y_m"])) for b in self.alerts.events()]
        return bound.known_part(sensor.privileged, events, self._known_incidents)

    # -------------------------------------------------------------- --dump-bev

    def _remember(self, sensor: Sensor) -> None:
        ego = sensor.ego
        box = np.array([ego["x_m"], ego["y_m"], ego["yaw_rad"], ego["length_m"], ego["width_m"]])
        agents = np.array(rows.columns(sensor.visible, rows.BOX_SPEED_KEYS[:5]), dtype=float).reshape(-1, 5)
        self._seen.append((float(sensor.t_s), box, agents))
        while self._seen and self._seen[0][0] < float(sensor.t_s) - BEV_HISTORY_S:
            self._seen.popleft()

    def _bev_pair(self, sensor: Sensor) -> np.ndarray:
        """(2, S, S, 3) uint8: the BEV now and ``dt_s`` ago (the nearest remembered frame)."""
        from react_cosim.vehicle.react import bev  # noqa: PLC0415 - opencv only when a BEV is needed

        if self._bev_cfg is None:
            self._bev_cfg = bev.BevConfig(draw_hazard=self.settings.bev_draw_hazard)
            self._road = bev.road_raster(self.msg.network, self.msg.buildings, self._bev_cfg.m_per_px)
        cfg, road = self._bev_cfg, self._road
        assert road is not None  # drawn with the configuration
        t = float(sensor.t_s)
        past = min(self._seen, key=lambda r: abs(r[0] - (t - cfg.dt_s)))
        now = self._seen[-1]
        hazards = None
        if cfg.draw_hazard:
            yaw = float(sensor.ego["yaw_rad"])
            hazards = np.array([[b["event_x_m"], b["event_y_m"], yaw, *bev.HAZARD_BOX_M] for b in self.alerts.events()],
                               dtype=float).reshape(-1, 5)
        return bev.render_pair((now[1], now[2]), (past[1], past[2]), cfg, road, hazards)

    def _watch(self, sensor: Sensor, nominal: list, wps: list) -> None:
        """This step's annotated view: into the video, and every ``dump_every`` steps into the dumps."""
        from react_cosim.vehicle import watch  # noqa: PLC0415 - opencv (and imageio) only when asked for
        from react_cosim.vehicle.react import annotate  # noqa: PLC0415

        step = int(sensor.step)
        dump = self.dump_dir is not None and step % self.dump_every == 0
        if self.video is None and not dump:
            return
        pair = self._pair if self._pair is not None else self._bev_pair(sensor)
        ego = sensor.ego
        cfg = self._bev_cfg
        assert cfg is not None  # set by the first BEV pair
        ov = watch.overlay(self, nominal, wps if self.fused else None)
        pose = (float(ego["x_m"]), float(ego["y_m"]), float(ego["yaw_rad"]))
        text, prompt_text = self._dump_text(sensor)
        view = annotate.annotated(pair, cfg, pose, float(sensor.t_s), ov, text,
                                  title=f"{self.settings.name} planner, seed {self.seed}, {self.ego_id}")
        if dump:
            assert self.dump_dir is not None  # dump is set only with a dump folder
            folder = Path(self.dump_dir) / str(self.msg.scenario) / self.settings.name / f"seed{self.seed}" / self.ego_id
            watch.save_dump(folder, step, pair, view, prompt_text)
        if self.video is not None:
            self._last_view = (view, sensor)
            self.video.add(self._video_frame(view, sensor))

    def _dump_text(self, sensor: Sensor) -> tuple[list[str], str | None]:
        """(lines beside the panels, the prompt file's text or None): the query's answer and prompt
        when REACT queried the backend this step, else the ego's state."""
        ego, st = sensor.ego, self.alerts.stats()
        lines = [f"speed {float(ego['speed_mps']):.1f} m/s, lane {ego['lane_id']}",
                 f"alerts accepted {st['accepted']}, hazards known {st['active']}",
                 "REACT fused plan" if self.fused else "nominal plan driven"]
        if self._query is None:
            return lines, None
        ctx, dw = self._query
        answer = prompt.format_residuals(dw) if dw is not None else "dW: keep the nominal plan"
        cfg = self._bev_cfg
        text = (prompt.build(ctx, "full", cfg.dt_s, cfg.tick_m) + "\n\n[compact]\n" + prompt.build(ctx, "compact")
                + f"\n\n[{self.backend.name} answer]\n{answer}\n")
        return lines + ["", f"{self.backend.name} answer:", *answer.splitlines()], text

    def _video_frame(self, view: np.ndarray, sensor: Sensor, collision: str | None = None) -> np.ndarray:
        from react_cosim.vehicle import watch  # noqa: PLC0415
        from react_cosim.vehicle.react import annotate  # noqa: PLC0415

        return np.concatenate([view, annotate.caption_strip(view.shape[1], watch.caption(sensor, self, collision))], 0)

    def close(self, reason: str = "") -> None:
        """The episode is over: finish the video (a collision holds the last frame, captioned)."""
        if self.video is None:
            return
        try:
            if reason.startswith("collided") and self._last_view is not None:
                from react_cosim.vehicle.watch import VIDEO_COLLISION_HOLD_FRAMES  # noqa: PLC0415

                frame = self._video_frame(*self._last_view, collision=reason)
                for _ in range(VIDEO_COLLISION_HOLD_FRAMES):
                    self.video.add(frame)
        finally:
            self._close_video()

    def _close_video(self) -> None:
        video, self.video = self.video, None
        if video is not None:
            try:
                video.close()
            except Exception as exc:
                print(f"ego {self.ego_id}: could not finish the video {video.path}: {exc}", file=sys.stderr, flush=True)
