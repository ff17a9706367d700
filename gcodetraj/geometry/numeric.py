"""Numerical tools shared by curves without closed forms (helices with spiral, splines).

Arc length by Gauss-Legendre quadrature on cells where the speed is smooth, inversion of
arc length by Newton's method, and closest points by dense sampling plus Newton refinement.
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


def closest_distance(curve, points, samples) -> np.ndarray:
    """Distance from each point to the curve: nearest sample, then Newton on s'.(s - p) = 0.

    The Newton step stays inside the bracket of the neighbouring samples, and the result is
    never worse than the nearest sample.
    """
    pts = np.atleast_2d(np.asarray(points, dtype=float))
    samples = np.asarray(samples, dtype=float)
    s = curve.at(samples, 0)
    m = len(samples)
    out = np.empty(len(pts))
    chunk = max(1, 2_000_000 // max(m, 1))
    for k in range(0, len(pts), chunk):
        p = pts[k : k + chunk]
        d2 = ((p[:, None, :] - s[None, :, :]) ** 2).sum(axis=2)
        j = d2.argmin(axis=1)
        best = np.sqrt(d2[np.arange(len(p)), j])
        lo = samples[np.maximum(j - 1, 0)]
        hi = samples[np.minimum(j + 1, m - 1)]
        u = samples[j]
        for _ in range(12):
            r = curve.at(u, 0) - p
            d1 = curve.at(u, 1)
            d2u = curve.at(u, 2)
            f = (d1 * r).sum(axis=1)
            fp = (d2u * r).sum(axis=1) + (d1 * d1).sum(axis=1)
            step = np.divide(f, fp, out=np.zeros_like(f), where=fp > 0)
            u = np.clip(u - step, lo, hi)
        d = np.linalg.norm(curve.at(u, 0) - p, axis=1)
        out[k : k + chunk] = np.minimum(d, best)
    return out
