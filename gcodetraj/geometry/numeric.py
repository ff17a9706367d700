"""Numerical tools shared by curves without closed forms (helices with spiral, splines).

Arc length by Gauss-Legendre quadrature on cells where the speed is smooth, inversion of
arc length by Newton's method, and closest points by sampled cells plus safeguarded Newton
refinement in every cell that could hold a nearer point.
"""

from __future__ import annotations

import numpy as np

_GL_X, _GL_W = np.polynomial.legendre.leggauss(10)
_GL_X = 0.5 * (_GL_X + 1.0)  # nodes on [0, 1]
_GL_W = 0.5 * _GL_W


def speed(curve, u) -> np.ndarray:
    return np.linalg.norm(curve.at(u, 1), axis=1)


def length_table(curve, breaks, cells_per_break: int = 8):
    """Parameters ``grid`` and cumulative arc length ``cum`` at them (cum[0] = 0).

    ``breaks`` are the parameters between which the speed is smooth (knots of a spline,
    or just 0 and 1); each interval is split into ``cells_per_break`` cells.
    """
    breaks = np.asarray(breaks, dtype=float)
    steps = np.linspace(0.0, 1.0, cells_per_break + 1)[:-1]
    a = breaks[:-1, None] + np.diff(breaks)[:, None] * steps[None, :]
    grid = np.append(a.ravel(), breaks[-1])
    lo, hi = grid[:-1], grid[1:]
    nodes = lo[:, None] + (hi - lo)[:, None] * _GL_X[None, :]
    v = speed(curve, nodes.ravel()).reshape(nodes.shape)
    cells = (v * _GL_W).sum(axis=1) * (hi - lo)
    return grid, np.concatenate(([0.0], np.cumsum(cells)))


def params_at_lengths(curve, grid, cum, targets) -> np.ndarray:
    """Parameters u with arc length s(u) = targets (Newton on each table cell)."""
    targets = np.clip(np.asarray(targets, dtype=float), 0.0, cum[-1])
    i = np.clip(np.searchsorted(cum, targets, side="right") - 1, 0, len(grid) - 2)
    lo, hi = grid[i], grid[i + 1]
    width = cum[i + 1] - cum[i]
    frac = np.divide(targets - cum[i], width, out=np.zeros_like(targets), where=width > 0)
    u = lo + frac * (hi - lo)
    for _ in range(6):
        nodes = lo[:, None] + (u - lo)[:, None] * _GL_X[None, :]
        part = (speed(curve, nodes.ravel()).reshape(nodes.shape) * _GL_W).sum(axis=1) * (u - lo)
        f = cum[i] + part - targets
        v = speed(curve, u)
        step = np.divide(f, v, out=np.zeros_like(f), where=v > 0)
        u = np.clip(u - step, lo, hi)
    return u


_NEWTON_STEPS = 60  # enough for bisection alone to shrink a cell by 2^-60


def _jet2(curve):
    return lambda u: (curve.at(u, 0), curve.at(u, 1), curve.at(u, 2))


def cell_lengths(curve, grid) -> np.ndarray:
    """Arc length of each cell [grid[i], grid[i + 1]] by Gauss-Legendre quadrature."""
    grid = np.asarray(grid, dtype=float)
    lo, hi = grid[:-1], grid[1:]
    nodes = lo[:, None] + (hi - lo)[:, None] * _GL_X[None, :]
    v = speed(curve, nodes.ravel()).reshape(nodes.shape)
    return (v * _GL_W).sum(axis=1) * (hi - lo)


def closest_distance(curve, points, samples, cell_length=None, cell_width=None,
                     jet=None) -> np.ndarray:
    """Distance from each point to the curve over u in [samples[0], samples[-1]].

    ``samples`` (increasing, both ends of the domain included) cut the curve into cells.
    A cell is skipped only when a lower bound on its distance exceeds the nearest sample:
    min(distance to its end samples) - cell_length / 2 (any curve point is within half the
    cell's arc length of one end) and, where ``cell_width`` is given, the distance to the
    cell's chord minus the width (the largest distance of a curve point of the cell from
    its chord, e.g. from the convex hull). ``cell_length`` must not under-estimate the arc
    length; by default it is 1.01 x the quadrature of the speed. In every other cell the
    minimum of f(u) = |s(u) - p|^2 is sought by safeguarded Newton on f' = 0 (``_refine``).
    The result is the least distance met, never worse than the nearest sample (so the end
    points u = samples[0], samples[-1] always count).

    The screening uses expanded squares (BLAS) with a margin for their rounding; every
    distance returned is computed directly.

    ``jet(u)`` may return (s, s', s'') in one call; by default ``curve.at`` thrice.
    """
    pts = np.atleast_2d(np.asarray(points, dtype=float))
    grid = np.asarray(samples, dtype=float)
    if len(pts) == 0:
        return np.zeros(0)
    jet = jet or _jet2(curve)
    s, d1, _ = jet(grid)
    m = len(grid)
    if m == 1:
        return np.linalg.norm(pts - s[0], axis=1)
    if cell_length is None:
        cell_length = 1.01 * cell_lengths(curve, grid)
    half = 0.5 * np.asarray(cell_length, dtype=float)
    width = None if cell_width is None else np.asarray(cell_width, dtype=float)
    centre = 0.5 * (s.max(axis=0) + s.min(axis=0))
    sc = s - centre
    ss = (sc * sc).sum(axis=1)
    chord = sc[1:] - sc[:-1]
    cc = (chord * chord).sum(axis=1)
    a_dot_chord = (sc[:-1] * chord).sum(axis=1)
    out = np.empty(len(pts))
    chunk = max(1, 2_000_000 // m)
    for k0 in range(0, len(pts), chunk):
        p = pts[k0 : k0 + chunk]
        q = p - centre
        qq = (q * q).sum(axis=1)
        d2 = np.maximum(qq[:, None] - 2.0 * (q @ sc.T) + ss[None, :], 0.0)
        # rounding of the expanded squares, as a distance
        margin = 4.0 * np.sqrt(1e-13 * (qq + ss.max())) + 1e-300
        j = d2.argmin(axis=1)
        d = np.sqrt(d2)
        lb = np.minimum(d[:, :-1], d[:, 1:]) - half[None, :]
        if width is not None:
            rc = q @ chord.T - a_dot_chord[None, :]  # (p - a).chord
            t = np.clip(np.divide(rc, cc[None, :], out=np.zeros_like(rc), where=cc[None, :] > 0),
                        0.0, 1.0)
            to_chord = np.sqrt(np.maximum(d2[:, :-1] - 2.0 * t * rc + t * t * cc[None, :], 0.0))
            lb = np.maximum(lb, to_chord - width[None, :])
        row, cell = np.nonzero(lb <= (d[np.arange(len(p)), j] + margin)[:, None])
        best = np.linalg.norm(s[j] - p, axis=1)  # the nearest sample, directly
        qr = p[row]
        g_lo = (d1[cell] * (s[cell] - qr)).sum(axis=1)  # f'/2 = s'.(s - p) at the cell ends
        g_hi = (d1[cell + 1] * (s[cell + 1] - qr)).sum(axis=1)
        found = _refine(jet, qr, grid[cell], grid[cell + 1], g_lo, g_hi)
        np.minimum.at(best, row, found)
        out[k0 : k0 + chunk] = best
    return out


def _refine(jet, q, lo, hi, g_lo, g_hi) -> np.ndarray:
    """Least |s(u) - q| met by safeguarded Newton on s'.(s - q) = 0 in each cell [lo, hi].

    Where s'.(s - q) goes from - to + across the cell a root is bracketed: Newton steps that
    leave the bracket or do not halve the previous step become bisections. Elsewhere Newton
    is clamped to the cell, heading downhill to its end where f is not convex there.
    """
    best = np.full(len(q), np.inf)
    bracketed = (g_lo < 0.0) & (g_hi > 0.0)
    a, b = lo.astype(float), hi.astype(float)
    with np.errstate(divide="ignore", invalid="ignore"):
        start = np.where(bracketed, lo - g_lo * (hi - lo) / (g_hi - g_lo), 0.5 * (lo + hi))
    x = np.where((start >= lo) & (start <= hi), start, 0.5 * (lo + hi))
    step_old = hi - lo
    live = np.arange(len(q))
    for _ in range(_NEWTON_STEPS):
        c0, c1, c2 = jet(x)
        r = c0 - q[live]
        best[live] = np.minimum(best[live], np.sqrt((r * r).sum(axis=1)))
        f1 = (c1 * r).sum(axis=1)
        f2 = (c2 * r).sum(axis=1) + (c1 * c1).sum(axis=1)
        br = bracketed[live]
        a = np.where(br & (f1 < 0.0), x, a)
        b = np.where(br & (f1 > 0.0), x, b)
        convex = f2 > 0.0
        newton = np.where(convex, x - np.divide(f1, f2, out=np.zeros_like(f1), where=convex),
                          np.where(f1 < 0.0, b, a))
        step = np.abs(newton - x)
        # the slowness test ignores steps at the rounding level, where Newton has converged
        bisect = br & ((newton < a) | (newton > b) | (step > 0.5 * step_old + 1e-14))
        nxt = np.where(bisect, 0.5 * (a + b), np.clip(newton, a, b))
        # a minimum at a cell end (f' pointing out of the cell) or a critical point: done
        settled = (f1 == 0.0) | (~br & (((x <= a) & (f1 >= 0.0)) | ((x >= b) & (f1 <= 0.0))))
        nxt = np.where(settled, x, nxt)
        step_old = np.where(bisect, 0.5 * (b - a), step)
        keep = np.abs(nxt - x) > 4e-16 * np.maximum(1.0, np.abs(x))
        if not np.any(keep):
            break
        live, x, a, b, step_old = live[keep], nxt[keep], a[keep], b[keep], step_old[keep]
    else:
        r = jet(x)[0] - q[live]
        best[live] = np.minimum(best[live], np.sqrt((r * r).sum(axis=1)))
    return best
