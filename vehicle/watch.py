"""What an ego leaves for people to look at (ego process): annotated BEV dumps (``--dump-bev``)
and the episode video (``--video``). Nothing here feeds back into planning.

Dumps go to ``DIR/<scenario>/<planner>/seed<N>/<ego>/``, every ``dump_every`` steps, for every planner:
``stepNNNNN_input_now.png`` and ``_input_past.png`` (the pair exactly as a model is given it),
``stepNNNNN_view.png`` (the annotated view: both panels labelled with their time, legend, metric
ticks, the alert's hazard, the nominal and fused plans, the answer) and ``stepNNNNN_prompt.txt``
(when a REACT query ran that step: its prompt and answer). The video (imageio with its ffmpeg
plugin; GIF through Pillow) shows the annotated view of every step over a caption strip: time,
speed, alert state, REACT active, and the collision at the end.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from react_cosim.vehicle.react import annotate, bev
from react_cosim.wire.messages import Sensor

VIDEO_COLLISION_HOLD_FRAMES = 10  # the last frame repeated, captioned with the collision
GIF_EVERY = 2                     # a GIF keeps every 2nd frame, at half size (Pillow holds all frames until it closes)


class EpisodeVideo:
    """Frames appended one by one to ``path`` (``fmt`` mp4 or gif) at ``fps``; opened at the first frame.
    MP4 streams to ffmpeg; a GIF (Pillow) keeps every GIF_EVERY-th frame at half size."""

    def __init__(self, path: str | Path, fmt: str, fps: float):
        self.path, self.fmt, self.fps = Path(path), fmt, float(fps)
        self._writer: Any = None  # an imageio writer, opened with the first frame
        self.frames = 0   # frames offered
        self._seen = 0

    def add(self, frame: np.ndarray) -> None:
        """Append one RGB frame (all frames of a video must have the same size)."""
        import imageio.v2 as imageio  # noqa: PLC0415 - only when a video is asked for

        self.frames += 1
        if self.fmt == "gif":
            self._seen += 1
            if (self._seen - 1) % GIF_EVERY:
                return
            import cv2  # noqa: PLC0415

            frame = cv2.resize(frame, (frame.shape[1] // 2, frame.shape[0] // 2), interpolation=cv2.INTER_AREA)
        if self._writer is None:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            if self.fmt == "gif":  # Pillow's frame duration is in milliseconds
                self._writer = imageio.get_writer(self.path, mode="I", duration=1000.0 * GIF_EVERY / self.fps, loop=0)
            else:
                self._writer = imageio.get_writer(self.path, format="FFMPEG", fps=self.fps, codec="libx264",
                                                  quality=6, macro_block_size=16, ffmpeg_log_level="error")
        self._writer.append_data(annotate.pad_to(frame))

    def close(self) -> None:
        """Finish the file (idempotent)."""
        if self._writer is not None:
            self._writer.close()
            self._writer = None


def overlay(agent, nominal: list, fused: list | None) -> annotate.Overlay:
    """The hazards the ego accepted and its plans, for the annotated view."""
    hazards = np.array([[b["event_x_m"], b["event_y_m"]] for b in agent.alerts.events()], dtype=float).reshape(-1, 2)
    nom = np.asarray(nominal, dtype=float)[:, 1:3]
    return annotate.Overlay(hazards_xy=hazards, nominal_xy=nom,
                            fused_xy=np.asarray(fused, dtype=float)[:, 1:3] if fused is not None else None)


def caption(sensor: Sensor, agent, collision: str | None = None) -> list[tuple[str, bool]]:
    """The video's caption items ``(text, alarm)``."""
    st = agent.alerts.stats()
    items = [(f"t {float(sensor.t_s):6.1f} s", False), (f"{float(sensor.ego['speed_mps']) * 3.6:5.1f} km/h", False),
             (f"alerts accepted {st['accepted']}, hazards {st['active']}", st["active"] > 0),
             ("REACT active" if agent.fused else "nominal plan", agent.fused)]
    if collision:
        items.append((collision.upper(), True))
    return items


def save_dump(folder: Path, step: int, pair: np.ndarray, view: np.ndarray, prompt_text: str | None) -> None:
    """One dump: the model input pair, the annotated view and (after a query) the prompt."""
    folder.mkdir(parents=True, exist_ok=True)
    stem = folder / f"step{int(step):05d}"
    bev.save_png(f"{stem}_input_now.png", pair[0])
    bev.save_png(f"{stem}_input_past.png", pair[1])
    bev.save_png(f"{stem}_view.png", view)
    if prompt_text is not None:
        Path(f"{stem}_prompt.txt").write_text(prompt_text, encoding="utf-8")
