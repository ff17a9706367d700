"""B-spline core: clamped knots, basis matrices, derivative control points, Bezier pieces.

Conventions: degree p, n control points, knot vector of n + p + 1 non-decreasing values,
curve domain [knots[p], knots[n]]. Knot-dependent matrices are cached per knot vector and
returned read-only, so callers may keep them but never change them.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

OPERATOR_CTRL = 64  # splines with more control points get their Bezier points without a cached operator


def _frozen(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


@lru_cache(maxsize=256)
def clamped_knots(degree: int, n_ctrl: int) -> np.ndarray:
    """Clamped knots on [0, 1] with uniform interior knots; length n_ctrl + degree + 1."""
    if degree < 0 or n_ctrl < degree + 1:
        raise ValueError(f"need n_ctrl >= degree + 1, got degree {degree}, n_ctrl {n_ctrl}")
    inner = np.linspace(0.0, 1.0, n_ctrl - degree + 1)
    return _frozen(np.concatenate([np.zeros(degree), inner, np.ones(degree)]))


def _check(knots: np.ndarray, degree: int) -> int:
    n = len(knots) - degree - 1
    if n < degree + 1 or np.any(np.diff(knots) < 0):
        raise ValueError(f"bad knot vector for degree {degree}: {knots}")
    return n


def nonzero_basis(knots, degree: int, u) -> tuple[np.ndarray, np.ndarray]:
    """The degree + 1 basis functions that can be non-zero at each u (Cox-de Boor).

    Returns ``first`` (len(u),), the index of the first active control point, and
    ``values`` (len(u), degree + 1), so that s(u) = sum_j values[:, j] * ctrl[first + j].
    u = knots[n] belongs to the last span, so it evaluates to the last control point.
    """
    knots = np.asarray(knots, dtype=float)
    u = np.atleast_1d(np.asarray(u, dtype=float))
    p = degree
    n = _check(knots, p)
    lo, hi = knots[p], knots[n]
    if np.any((u < lo) | (u > hi)) or np.any(np.isnan(u)):
        raise ValueError(f"u outside the domain [{lo}, {hi}]")
    span = np.clip(np.searchsorted(knots, u, side="right") - 1, p, n - 1)
    values = np.zeros((len(u), p + 1))
    values[:, 0] = 1.0
    left = np.empty((len(u), p + 1))
    right = np.empty((len(u), p + 1))
    for j in range(1, p + 1):
        left[:, j] = u - knots[span + 1 - j]
        right[:, j] = knots[span + j] - u
        saved = np.zeros(len(u))
        for r in range(j):
            den = right[:, r + 1] + left[:, j - r]
            temp = np.divide(values[:, r], den, out=np.zeros(len(u)), where=den != 0)
            values[:, r] = saved + right[:, r + 1] * temp
            saved = left[:, j - r] * temp
        values[:, j] = saved
    return span - p, values


def basis_matrix(knots, degree: int, u, order: int = 0) -> np.ndarray:
    """Dense matrix B (len(u), n_ctrl) with s^(order)(u) = B @ ctrl."""
    knots = np.asarray(knots, dtype=float)
    n = _check(knots, degree)
    u = np.atleast_1d(np.asarray(u, dtype=float))
    if order > degree:
        return np.zeros((len(u), n))
    inner = knots[order:len(knots) - order]
    first, values = nonzero_basis(inner, degree - order, u)
    dense = np.zeros((len(u), n - order))
    cols = first[:, None] + np.arange(degree - order + 1)
    np.put_along_axis(dense, cols, values, axis=1)
    if order == 0:
        return dense
    return dense @ derivative_operator(knots, degree, order)


def derivative_operator(knots, degree: int, order: int) -> np.ndarray:
    """Dense (n_ctrl - order, n_ctrl) map from control points to order-th derivative control points.

    Level r lives on the knots with r knots dropped at each end (METHOD.md errata 2 and 3):
    c^(r)_i = (p - r + 1) / (u_{i+p+1} - u_{i+r}) * (c^(r-1)_{i+1} - c^(r-1)_i), with the
    original knots u. A zero knot difference belongs to an empty span and gives 0.
    """
    knots = np.asarray(knots, dtype=float)
    _check(knots, degree)
    if not 0 <= order <= degree:
        raise ValueError(f"derivative order {order} outside 0..{degree}")
    return _derivative_operator(tuple(knots.tolist()), degree, order)


@lru_cache(maxsize=1024)
def _derivative_operator(knots: tuple, degree: int, order: int) -> np.ndarray:
    u = np.asarray(knots)
    n = len(u) - degree - 1
    op = np.eye(n)
    for r in range(1, order + 1):
        op = _level_scale(u, degree, n, r)[:, None] * (op[1:] - op[:-1])
    return _frozen(op)


def _level_scale(u: np.ndarray, p: int, n: int, r: int) -> np.ndarray:
    """(p - r + 1) / (u_{i+p+1} - u_{i+r}) for the n - r differences of level r (0 on an empty span)."""
    i = np.arange(n - r)
    gap = u[i + p + 1] - u[i + r]
    return np.divide(p - r + 1, gap, out=np.zeros(n - r), where=gap > 0)


def derivative_control_points(ctrl, knots, degree: int, order: int, axis: int = 0) -> np.ndarray:
    """Control points of the order-th derivative (degree - order, knots trimmed by order at each
    end); the points run along ``axis``. Taken by repeated differences, not through the operator:
    equal neighbouring points then give an exact 0 (a rest at a piece's end stays exact; the
    operator's rounded row sums left 1.6e-9 mm/s^2 at the end of a 27-point piece)."""
    u = np.asarray(knots, dtype=float)
    _check(u, degree)
    c = np.moveaxis(np.asarray(ctrl, dtype=float), axis, 0)
    n = c.shape[0]
    for r in range(1, order + 1):
        c = _level_scale(u, degree, n, r).reshape((-1,) + (1,) * (c.ndim - 1)) * (c[1:] - c[:-1])
    return np.moveaxis(c, 0, axis)


def insert_knot(ctrl, knots, degree: int, u: float) -> tuple[np.ndarray, np.ndarray]:
    """Boehm's insertion of one knot u inside the domain; the curve is unchanged. Returns (ctrl, knots)."""
    ctrl = np.asarray(ctrl, dtype=float)
    knots = np.asarray(knots, dtype=float)
    p = degree
    n = _check(knots, p)
    if not knots[p] < u < knots[n]:
        raise ValueError(f"knot {u} not inside the domain ({knots[p]}, {knots[n]})")
    k = int(np.clip(np.searchsorted(knots, u, side="right") - 1, p, n - 1))
    i = np.arange(k - p + 1, k + 1)
    alpha = (u - knots[i]) / (knots[i + p] - knots[i])
    alpha = alpha.reshape((-1,) + (1,) * (ctrl.ndim - 1))
    mixed = alpha * ctrl[i] + (1.0 - alpha) * ctrl[i - 1]
    new_ctrl = np.concatenate([ctrl[: k - p + 1], mixed, ctrl[k:]])
    return new_ctrl, np.insert(knots, k + 1, u)


def bezier_pieces(ctrl, knots, degree: int) -> np.ndarray:
    """Bezier control points of every non-empty knot span; shape (n_spans, degree + 1, ...).

    Each piece's points bound that span's curve (convex hull), tighter than the B-spline's
    own control points; apply to derivative control points for span-wise derivative bounds.
    """
    ctrl = np.asarray(ctrl, dtype=float)
    knots = np.asarray(knots, dtype=float)
    n = _check(knots, degree)
    if n > OPERATOR_CTRL:  # a long fitted curve: each insertion on the points is O(n), on the operator O(n^2)
        return _raise_knots(ctrl, knots, degree)
    m = _bezier_operator(tuple(knots.tolist()), degree)
    return np.tensordot(m, ctrl, axes=(2, 0))


@lru_cache(maxsize=256)
def _bezier_operator(knots: tuple, degree: int) -> np.ndarray:
    """(n_spans, degree + 1, n_ctrl): raise every interior knot to multiplicity degree."""
    u = np.asarray(knots)
    return _frozen(_raise_knots(np.eye(len(u) - degree - 1), u, degree))


def _raise_knots(points: np.ndarray, u: np.ndarray, p: int) -> np.ndarray:
    """The Bezier points of every non-empty span: each interior knot inserted up to multiplicity p."""
    n = len(u) - p - 1
    kn = u
    for x in np.unique(u[p + 1:n]):
        for _ in range(p - int(np.sum(u == x))):
            points, kn = insert_knot(points, kn, p, x)
    left_ends = np.unique(u[p:n + 1])[:-1]
    first = np.searchsorted(kn, left_ends, side="right") - 1 - p
    return points[first[:, None] + np.arange(p + 1)]
