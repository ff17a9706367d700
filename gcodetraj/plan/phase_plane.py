"""Time-optimal speed along a smooth piece under per-axis velocity and acceleration limits and
the programmed feed, without jerk (phase plane; Bobrow, in the discrete form of TOPP-RA,
Pham & Pham 2018).

The piece's own parameter u (exact_path.SmoothPath.u_derivatives, no end ramps) on a grid
equally spaced in arc length; the state x = (du/dt)^2 at the grid points and u'' = y constant
on each interval, so x_{k+1} = x_k + 2 d_k y_k and the interval takes 2 d_k / (sqrt x_k +
sqrt x_{k+1}). At each grid point, per axis, |q_i'| sqrt(x) <= v_i, |q_i' y + q_i'' x| <= a_i,
and |q'| sqrt(x) <= F. A backward pass gives the largest x from which the end is reachable, a
greedy forward pass the time-optimal profile under it; both are closed-form per step (the
constraints are linear in x and y).

Rest to rest, its time is a lower bound on any motion along the piece that keeps the limits,
jerk-limited or not: bench/bench_exact.py measures exact mode against it.
"""

from __future__ import annotations

import numpy as np

from gcodetraj.plan.exact_path import SmoothPath

_STILL = 1e-12  # an axis whose |q_i'| is below this share of |q'| is not moving there


def arc_length_grid(path: SmoothPath, points: int) -> np.ndarray:
    """points + 1 values of u in [0, 1] equally spaced in arc length (trapezoid rule on 8 times
    as many points)."""
    u = np.linspace(0.0, 1.0, 8 * points + 1)
    speed = np.linalg.norm(path.u_derivatives(u)[1], axis=1)
    s = np.concatenate([[0.0], np.cumsum(0.5 * (speed[1:] + speed[:-1]) * np.diff(u))])
    return np.interp(np.linspace(0.0, s[-1], points + 1), s, u)


def speed_profile(path: SmoothPath, limits, points: int) -> tuple[np.ndarray, np.ndarray]:
    """(u, x): the grid and the time-optimal x = (du/dt)^2 on it, at rest at both ends."""
    v, a, _ = (np.asarray(x, dtype=float) for x in limits)
    u = arc_length_grid(path, points)
    _, q1, q2, _ = path.u_derivatives(u)
    sub = np.clip(np.searchsorted(path.breaks, u, side="right") - 1, 0, len(path.subs) - 1)
    feed = np.array([s.seg.feed for s in path.subs], dtype=float)[sub]
    speed = np.linalg.norm(q1, axis=1)
    p = np.abs(q1)
    moving = p > _STILL * speed[:, None]
    with np.errstate(divide="ignore", invalid="ignore"):
        # velocity and feed caps on x; an axis that is still there: |q_i''| x <= a_i
        cap = np.min(np.where(p > 0, (v / p) ** 2, np.inf), axis=1)
        cap = np.minimum(cap, np.where(np.isfinite(feed), (feed / speed) ** 2, np.inf))
        cap = np.minimum(cap, np.min(np.where(moving, np.inf, a / np.abs(q2)), axis=1))
        # moving axes: y in [-c_i - r_i x, c_i - r_i x]
        c = np.where(moving, a / p, np.inf)
        r = np.where(moving, np.sign(q1) * q2 / p, 0.0)
        # some y exists where every lower end is below every upper end: x (r_j - r_i) <= c_i + c_j
        dr = r[:, None, :] - r[:, :, None]
        pair = np.where(dr > 0, (c[:, :, None] + c[:, None, :]) / dr, np.inf)
    cap = np.minimum(cap, pair.reshape(len(u), -1).min(axis=1))
    cap[0] = cap[-1] = 0.0
    d = np.diff(u)
    return u, _forward(_backward(cap, c, r, d), c, r, d)


def motion_time(u: np.ndarray, x: np.ndarray) -> float:
    """Time of a profile from speed_profile (u'' constant on each interval)."""
    rate = np.sqrt(x[1:]) + np.sqrt(x[:-1])
    with np.errstate(divide="ignore"):
        return float(np.sum(2.0 * np.diff(u) / rate))


def _backward(cap, c, r, d) -> np.ndarray:
    """Largest x_k from which the end is reachable: some y >= -c_i - r_i x_k (all i) with
    0 <= x_k + 2 d_k y <= x_{k+1}."""
    back = cap.copy()
    h = 2.0 * d
    slope = 1.0 - h[:, None] * r[:-1]
    pos, neg = slope > 0, slope < 0
    num = h[:, None] * c[:-1]
    for k in range(len(d) - 1, -1, -1):
        up = np.where(pos[k], (back[k + 1] + num[k]) / np.where(pos[k], slope[k], 1.0), np.inf)
        down = np.where(neg[k], num[k] / np.where(neg[k], -slope[k], 1.0), np.inf)  # x + h (upper) >= 0
        back[k] = min(back[k], up.min(), down.min())
    return back


def _forward(back, c, r, d) -> np.ndarray:
    """The greedy forward pass: the largest y_k that keeps x_{k+1} reachable and controllable."""
    x = np.empty_like(back)
    x[0] = back[0]
    for k in range(len(d)):
        top = np.min(c[k] - r[k] * x[k])
        x[k + 1] = min(back[k + 1], max(x[k] + 2.0 * d[k] * top, 0.0))
    return x
