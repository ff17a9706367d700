"""Bezier pieces: Bernstein basis, de Casteljau subdivision, hodographs.

Control points are arrays of shape (degree + 1, dim); rational curves pass homogeneous
points (w x, w y, w z, w) and every operation here is linear in them.
"""

from __future__ import annotations

from math import comb, perm

import numpy as np


def bernstein(degree: int, t: np.ndarray) -> np.ndarray:
    """Basis values B_i^degree(t); shape (len(t), degree + 1)."""
    t = np.asarray(t, dtype=float)[:, None]
    i = np.arange(degree + 1)[None, :]
    coef = np.array([comb(degree, k) for k in range(degree + 1)], dtype=float)
    return coef * t**i * (1.0 - t) ** (degree - i)


def split(ctrl: np.ndarray, t: float) -> tuple[np.ndarray, np.ndarray]:
    """de Casteljau at t: control points of the pieces on [0, t] and [t, 1]."""
    pts = np.array(ctrl, dtype=float)
    left, right = [pts[0]], [pts[-1]]
    while len(pts) > 1:
        pts = (1.0 - t) * pts[:-1] + t * pts[1:]
        left.append(pts[0])
        right.append(pts[-1])
    return np.array(left), np.array(right[::-1])


def halves(ctrl: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """de Casteljau at t = 1/2 of many curves at once: ctrl (k, degree + 1, dim) -> the
    control points of the k left and k right halves, each (k, degree + 1, dim)."""
    pts = np.array(ctrl, dtype=float)
    left, right = [pts[:, 0]], [pts[:, -1]]
    while pts.shape[1] > 1:
        pts = 0.5 * (pts[:, :-1] + pts[:, 1:])
        left.append(pts[:, 0])
        right.append(pts[:, -1])
    return np.stack(left, axis=1), np.stack(right[::-1], axis=1)


def restrict(ctrl: np.ndarray, t0: float, t1: float) -> np.ndarray:
    """Control points of the same curve re-parameterised on [t0, t1] (0 <= t0 < t1 <= 1)."""
    head = ctrl if t1 >= 1.0 else split(ctrl, t1)[0]
    return head if t0 <= 0.0 else split(head, t0 / t1)[1]


def restrict_many(ctrl: np.ndarray, t0: np.ndarray, t1: np.ndarray) -> np.ndarray:
    """restrict for many curves at once: ctrl (k, degree + 1, dim), each on its own [t0, t1]
    (0 <= t0 < t1 <= 1); the left part at t1, then the right part of that at t0 / t1."""
    def left(pts, t):
        out = [pts[:, 0]]
        while pts.shape[1] > 1:
            pts = (1.0 - t) * pts[:, :-1] + t * pts[:, 1:]
            out.append(pts[:, 0])
        return np.stack(out, axis=1)

    t0 = np.asarray(t0, float)[:, None, None]
    t1 = np.asarray(t1, float)[:, None, None]
    head = left(np.asarray(ctrl, float), t1)
    # the right part on [s, 1] is the reversed left part of the reversed curve on [0, 1 - s]
    return left(head[:, ::-1], 1.0 - t0 / t1)[:, ::-1]


def hodograph(ctrl: np.ndarray, order: int) -> np.ndarray:
    """Control points of the order-th derivative on the unit interval (degree - order)."""
    degree = len(ctrl) - 1
    if order > degree:
        return np.zeros((1,) + np.shape(ctrl)[1:])
    return perm(degree, order) * np.diff(ctrl, n=order, axis=0)
