"""A uniform grid over static segments (building edges), built once per network. Pure numpy.

Line of sight tests each ray against the building edges; a city has thousands of them and a ray
reaches only a few. ``SegmentGrid.near(box)`` returns the edges whose bounding boxes overlap a
query rectangle, a superset of every edge a segment inside that rectangle can cross, so a test
against the returned edges gives exactly the answer of a test against all of them.

Shapes: segments (S, 2, 2) ``[[x0_m, y0_m], [x1_m, y1_m]]``; rectangles ``(xmin, ymin, xmax, ymax)`` (m).
"""
from __future__ import annotations

import math

import numpy as np

DEFAULT_CELL_M = 25.0


class SegmentGrid:
    """Segments bucketed by the grid cells their bounding boxes overlap (cell side ``cell_m``, m)."""

    def __init__(self, segments: np.ndarray, cell_m: float = DEFAULT_CELL_M):
        seg = np.asarray(segments, dtype=float).reshape(-1, 2, 2)
        if cell_m <= 0:
            raise ValueError(f"cell_m must be > 0, got {cell_m}")
        self.segments, self.cell_m = seg, float(cell_m)
        self._cells: dict[tuple[int, int], np.ndarray] = {}
        if not len(seg):
            return
        lo = np.floor(seg.min(axis=1) / self.cell_m).astype(np.int64)  # (S, 2) first cell per axis
        hi = np.floor(seg.max(axis=1) / self.cell_m).astype(np.int64)  # (S, 2) last cell per axis
        buckets: dict[tuple[int, int], list[int]] = {}
        for k in range(len(seg)):
            for cx in range(lo[k, 0], hi[k, 0] + 1):
                for cy in range(lo[k, 1], hi[k, 1] + 1):
                    buckets.setdefault((cx, cy), []).append(k)
        self._cells = {c: np.asarray(v, dtype=np.int64) for c, v in buckets.items()}

    def __len__(self) -> int:
        return len(self.segments)

    def near_indices(self, xmin: float, ymin: float, xmax: float, ymax: float) -> np.ndarray:
        """Sorted indices of the segments in the grid cells that the rectangle overlaps."""
        if not self._cells:
            return np.zeros(0, dtype=np.int64)
        c = self.cell_m
        x0, x1 = math.floor(xmin / c), math.floor(xmax / c)
        y0, y1 = math.floor(ymin / c), math.floor(ymax / c)
        if (x1 - x0 + 1) * (y1 - y0 + 1) > len(self._cells):  # a huge query: walk the occupied cells
            found = [v for (cx, cy), v in self._cells.items() if x0 <= cx <= x1 and y0 <= cy <= y1]
        else:
            found = [v for cx in range(x0, x1 + 1) for cy in range(y0, y1 + 1) if (v := self._cells.get((cx, cy))) is not None]
        if not found:
            return np.zeros(0, dtype=np.int64)
        return np.unique(np.concatenate(found))

    def near(self, xmin: float, ymin: float, xmax: float, ymax: float) -> np.ndarray:
        """(K, 2, 2) the segments that may reach into the rectangle (every one that does, and a few more)."""
        near: np.ndarray = self.segments[self.near_indices(xmin, ymin, xmax, ymax)]
        return near
