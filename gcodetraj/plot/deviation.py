"""Distance of every table row to the programmed path, and the worst separated corners."""

from __future__ import annotations

import numpy as np

NEIGHBOURS = 2  # segments either side of the row's line that can hold its nearest point


def deviations(program, table, tolerance) -> tuple[np.ndarray, np.ndarray]:
    """(distance mm, tolerance mm of the nearest segment) per row, over nearby segments."""
    segs = program.segments
    seg_line = np.array([s.line for s in segs])
    tol = np.array([float(tolerance(s)) for s in segs])
    idx = np.clip(np.searchsorted(seg_line, table.line, side="left"), 0, len(segs) - 1)
    order = np.argsort(idx, kind="stable")
    dist = np.full(len(table), np.inf)
    near_tol = np.full(len(table), tol.max() if len(tol) else 1.0)
    for s, seg in enumerate(segs):
        lo, hi = np.searchsorted(idx[order], [s - NEIGHBOURS, s + NEIGHBOURS + 1])
        rows = order[lo:hi]
        if len(rows):
            d = seg.distance(table.p[rows])
            better = d < dist[rows]
            dist[rows[better]] = d[better]
            near_tol[rows[better]] = tol[s]
    return dist, near_tol


def worst_corners(points: np.ndarray, lines: np.ndarray, dist: np.ndarray, count: int, spacing: float) -> list[int]:
    """Rows of the ``count`` largest deviations, on different source lines and ``spacing`` mm apart."""
    picked: list[int] = []
    for row in np.argsort(-dist, kind="stable"):
        if len(picked) == count:
            break
        if all(lines[row] != lines[p] and np.linalg.norm(points[row] - points[p]) >= spacing for p in picked):
            picked.append(int(row))
    return picked
