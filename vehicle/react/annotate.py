"""Annotated views of a BEV pair for people (``--dump-bev`` and ``--video``), never for the model.
Pure (numpy + opencv-python-headless).

The model's input stays as it is; beside it (or in a video frame) the same two panels are drawn
enlarged, each labelled with its time, with a legend, metric ticks in metres, the hazard of the
accepted alerts as an outlined box (the ego drawn over everything), the nominal plan and the fused plan as polylines, and lines of
text (the model's answer, or the video's caption strip). Images are RGB uint8 (H, W, 3).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

from react_cosim.vehicle.react.bev import AGENT_RGB, AXIS_RGB, EGO_RGB, HAZARD_BOX_M, HAZARD_RGB, BevConfig, map_to_bev

SCALE = 4                      # panel pixels per model pixel
NOMINAL_RGB = (0, 200, 255)
FUSED_RGB = (255, 150, 0)
TEXT_RGB = (20, 20, 20)
PAPER_RGB = (250, 250, 250)
FONT = cv2.FONT_HERSHEY_SIMPLEX
LEGEND = (("ego", EGO_RGB), ("road users seen", AGENT_RGB), ("hazard (alert)", HAZARD_RGB),
          ("nominal plan", NOMINAL_RGB), ("fused plan", FUSED_RGB), ("axes, tick = {tick} m", AXIS_RGB))


@dataclass
class Overlay:
    """What is drawn over both panels, in the map frame (m): hazard positions (K, 2), the nominal
    and fused plans (P, 2) box-centre polylines (None: not drawn)."""

    hazards_xy: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    nominal_xy: np.ndarray | None = None
    fused_xy: np.ndarray | None = None


def _to_px(m: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """(K, 2) map points -> (K, 2) int32 panel pixels (SCALE applied)."""
    xy = np.asarray(xy, dtype=float).reshape(-1, 2)
    uv = (m[:2, :2] @ xy.T).T + m[:2, 2]
    return np.rint(uv * SCALE + (SCALE - 1) / 2).astype(np.int32)


def _panel(img: np.ndarray, m: np.ndarray, ov: Overlay, ego_yaw: float, label: str) -> np.ndarray:
    """One enlarged panel: the hazards outlined (never filled or crossed, so what lies under them
    stays visible), the plans, then the ego drawn again on top of all of it (``_ego_mask``)."""
    big = np.kron(img, np.ones((SCALE, SCALE, 1), dtype=np.uint8))
    ego = _ego_mask(big)
    for hx, hy in np.asarray(ov.hazards_xy, dtype=float).reshape(-1, 2):
        c, s = np.cos(ego_yaw), np.sin(ego_yaw)
        hl, hw = HAZARD_BOX_M[0] / 2, HAZARD_BOX_M[1] / 2
        corners = np.array([[hx + c * a - s * b, hy + s * a + c * b] for a, b in ((hl, hw), (hl, -hw), (-hl, -hw), (-hl, hw))])
        cv2.polylines(big, [_to_px(m, corners)], True, HAZARD_RGB, 2)
    for xy, rgb in ((ov.nominal_xy, NOMINAL_RGB), (ov.fused_xy, FUSED_RGB)):
        if xy is not None and len(xy) >= 2:
            cv2.polylines(big, [_to_px(m, xy)], False, rgb, 2)
    big[ego] = EGO_RGB  # the ego last: no overlay hides it
    cv2.rectangle(big, (0, 0), (big.shape[1] - 1, 18), (0, 0, 0), -1)
    cv2.putText(big, label, (4, 13), FONT, 0.42, (255, 255, 255), 1, cv2.LINE_AA)
    return big


def _ego_mask(big: np.ndarray) -> np.ndarray:
    """(H, W) bool: the ego's pixels of a panel, with the axis strokes that cross its box (the model's
    input draws the axes over the ego; a person should see the whole ego)."""
    ego = (big == np.array(EGO_RGB, dtype=np.uint8)).all(axis=2)
    if ego.any():
        rows, cols = np.nonzero(ego)
        box = np.zeros_like(ego)
        box[rows.min():rows.max() + 1, cols.min():cols.max() + 1] = True
        ego |= box & (big == np.array(AXIS_RGB, dtype=np.uint8)).all(axis=2)
    return ego


def _ticks(panel: np.ndarray, cfg: BevConfig) -> None:
    """Label the axis ticks ahead of the ego in metres (every tick, up the vertical stroke)."""
    u0, v0 = cfg.anchor
    step_px = cfg.tick_m / cfg.m_per_px
    k = 1
    while v0 - k * step_px > 2:
        v = int(round((v0 - k * step_px) * SCALE + (SCALE - 1) / 2))
        if v > 22:
            cv2.putText(panel, f"{k * cfg.tick_m:.0f} m", (u0 * SCALE + 8, v + 4), FONT, 0.35, AXIS_RGB, 1, cv2.LINE_AA)
        k += 1


TEXT_SCALE = 0.38  # font scale of the text column


def _fits(text: str, width_px: int) -> bool:
    return cv2.getTextSize(text, FONT, TEXT_SCALE, 1)[0][0] <= width_px


def wrap_px(line: str, width_px: int) -> list[str]:
    """``line`` broken into pieces no wider than ``width_px`` pixels in the text column's font:
    between words (at spaces), never inside one; a word wider than the column by itself is cut
    after a comma, or as a last resort where it must. Joined with spaces they give ``line`` back."""
    out: list[str] = []
    for word in line.split(" "):
        if out and _fits(f"{out[-1]} {word}", width_px):
            out[-1] = f"{out[-1]} {word}"
            continue
        while not _fits(word, width_px) and len(word) > 1:
            cut = _cut(word, width_px)
            out.append(word[:cut])
            word = word[cut:]
        out.append(word)
    return out or [""]


def _cut(word: str, width_px: int) -> int:
    """Where to cut an over-wide word: after its last comma that fits, else after the last character that does."""
    n = max(1, max(k for k in range(1, len(word) + 1) if k == 1 or _fits(word[:k], width_px)))
    comma = word.rfind(",", 0, n)
    return comma + 1 if comma > 0 else n


def _text_column(lines: list[str], height: int, width: int, title: str | None = None) -> np.ndarray:
    col = np.full((height, width, 3), PAPER_RGB, dtype=np.uint8)
    y = 16
    if title:
        cv2.putText(col, title, (6, y), FONT, 0.45, TEXT_RGB, 1, cv2.LINE_AA)
        y += 20
    for line in lines:
        for chunk in wrap_px(line, width - 12):
            if y > height - 4:
                return col
            cv2.putText(col, chunk, (6, y), FONT, TEXT_SCALE, TEXT_RGB, 1, cv2.LINE_AA)
            y += 15
    return col


def _legend(height: int, width: int, cfg: BevConfig) -> np.ndarray:
    col = np.full((height, width, 3), PAPER_RGB, dtype=np.uint8)
    cv2.putText(col, "legend", (6, 16), FONT, 0.45, TEXT_RGB, 1, cv2.LINE_AA)
    for i, (name, rgb) in enumerate(LEGEND):
        y = 36 + 20 * i
        cv2.rectangle(col, (6, y - 9), (22, y + 3), rgb, -1)
        cv2.putText(col, name.format(tick=f"{cfg.tick_m:.0f}"), (28, y), FONT, 0.38, TEXT_RGB, 1, cv2.LINE_AA)
    return col


def annotated(pair: np.ndarray, cfg: BevConfig, ego_pose: tuple[float, float, float], t_s: float, ov: Overlay,
              text: list[str], title: str | None = None, legend: bool = True) -> np.ndarray:
    """Both panels of ``pair`` (2, S, S, 3) enlarged and labelled ("now, t = ..." and "t - dt"),
    with the overlay in the current ego frame, the legend and ``text`` in a column beside them."""
    m = map_to_bev((ego_pose[0], ego_pose[1]), ego_pose[2], cfg)
    now = _panel(pair[0], m, ov, ego_pose[2], f"now, t = {t_s:.1f} s")
    past = _panel(pair[1], m, Overlay(hazards_xy=ov.hazards_xy), ego_pose[2], f"{cfg.dt_s:g} s ago, t = {t_s - cfg.dt_s:.1f} s")
    _ticks(now, cfg)
    h = now.shape[0]
    gap = np.full((h, 6, 3), 255, dtype=np.uint8)
    parts = [now, gap, past]
    if legend:
        parts += [gap, _legend(h, 190, cfg)]
    parts += [gap, _text_column(text, h, 300, title)]
    return np.concatenate(parts, axis=1)


def caption_strip(width: int, items: list[tuple[str, bool]]) -> np.ndarray:
    """A strip (30, width, 3) of ``(text, alarm)`` items; alarm items are drawn in red."""
    strip = np.full((30, width, 3), (235, 235, 235), dtype=np.uint8)
    x = 6
    for text, alarm in items:
        cv2.putText(strip, text, (x, 20), FONT, 0.5, (200, 0, 0) if alarm else TEXT_RGB, 1, cv2.LINE_AA)
        x += int(cv2.getTextSize(text, FONT, 0.5, 1)[0][0]) + 18
    return strip


def pad_to(img: np.ndarray, multiple: int = 16) -> np.ndarray:
    """Pad right and bottom with white so both sides are multiples of ``multiple`` (video encoders)."""
    h, w = img.shape[:2]
    ph, pw = (-h) % multiple, (-w) % multiple
    if not ph and not pw:
        return img
    return np.pad(img, ((0, ph), (0, pw), (0, 0)), constant_values=255)
