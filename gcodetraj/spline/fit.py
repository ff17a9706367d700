"""Fitting a degree-5 (6th-order) B-spline to via-points (thesis ch. 2.2). Entry call: fit_curve.

- Parameters: centripetal, METHOD.md erratum 1: u_i = u_{i-1} + sqrt|d_i - d_{i-1}| / D.
- Interpolation (2.16)-(2.20): one control point per via-point, knots by averaging.
- Approximation (2.21)-(2.24): K control points, first and last fixed on the end via-points,
  the rest by least squares; knots by Piegl and Tiller (The NURBS Book, (9.68)-(9.69)):
  d = (m + 1) / (K - p), u_{p+j} = (1 - a) u_{i-1} + a u_i with i = int(j d), a = j d - i.
  The thesis prints a = j d - 1, which leaves [0, 1] for j d > 2.
- ``end_rest`` (the linear-reparameterisation baseline, thesis text after (3.36)): four more
  control points so that s' = s'' = 0 at both ends. For a clamped spline that is
  c_0 = c_1 = c_2 and c_{n-3} = c_{n-2} = c_{n-1}; interpolation then averages its knots over
  the parameters with each end taken three times (one per end condition).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import cho_solve_banded, cholesky_banded

from gcodetraj.numerics import TINY
from gcodetraj.spline.bspline import basis_matrix

DEGREE = 5
METHODS = ("interpolate", "approximate")
REPEAT = 1e-6  # relative to the chain's length
SINGULAR = 1e-12  # smallest Cholesky pivot of the normal equations, relative to the largest


class FitError(ValueError):
    """The via-points cannot be fitted as asked; ``index`` is the via-point at fault, if one is."""

    def __init__(self, message: str, index: int | None = None):
        super().__init__(message)
        self.index = index


@dataclass(frozen=True)
class Fit:
    ctrl: np.ndarray  # (n, 3)
    knots: np.ndarray
    params: np.ndarray  # the via-points' parameters


def centripetal_params(points: np.ndarray) -> np.ndarray:
    """u_0 = 0, u_i = u_{i-1} + sqrt|d_i - d_{i-1}| / D (erratum 1).

    A via-point within REPEAT of the chain's length from the one before is an error: the two
    would get (nearly) one parameter and the fitting matrix would be (nearly) singular."""
    chord = np.linalg.norm(np.diff(points, axis=0), axis=1)
    close = chord <= REPEAT * max(chord.sum(), TINY)
    if np.any(close):
        i = int(np.argmax(close)) + 1
        raise FitError(f"via-point {i} repeats the one before it ({chord[i - 1]:.3g} mm apart): drop one of them", i)
    step = np.sqrt(chord)
    u = np.concatenate([[0.0], np.cumsum(step) / step.sum()])
    u[-1] = 1.0
    return u


def chord_params(points: np.ndarray) -> np.ndarray:
    """u_i proportional to the polyline's length up to via-point i: for approximating dense,
    nearly smooth via-points (CAM moves), where the least-squares residual at u_i should be a
    distance across the path, not along it (centripetal parameters run ahead of short moves)."""
    chord = np.linalg.norm(np.diff(points, axis=0), axis=1)
    u = np.concatenate([[0.0], np.cumsum(chord) / chord.sum()])
    u[-1] = 1.0
    return u


def averaged_knots(params: np.ndarray, degree: int = DEGREE) -> np.ndarray:
    """(2.20): u_{j+p} = (1/p) sum_{i=j}^{j+p-1} params_i, j = 1 .. n - p - 1, clamped ends."""
    n, p = len(params), degree
    inner = [params[j:j + p].mean() for j in range(1, n - p)]
    return np.concatenate([np.zeros(p + 1), inner, np.ones(p + 1)])


def approximation_knots(params: np.ndarray, n_ctrl: int, degree: int = DEGREE) -> np.ndarray:
    """Piegl-Tiller (9.68)-(9.69): every knot span holds at least one parameter."""
    p, m1 = degree, len(params)
    d = m1 / (n_ctrl - p)
    inner = []
    for j in range(1, n_ctrl - p):
        i = int(j * d)
        a = j * d - i
        inner.append((1.0 - a) * params[i - 1] + a * params[i])
    return np.concatenate([np.zeros(p + 1), inner, np.ones(p + 1)])


def fit_curve(points, method: str = "interpolate", n_ctrl: int | None = None, end_rest: bool = False,
              params: str = "centripetal") -> Fit:
    """Control points and knots of the degree-5 B-spline through (or near) ``points`` (m, 3).
    ``params``: "centripetal" (the thesis, erratum 1) or "chord" (chord_params)."""
    pts = np.asarray(points, float)
    p, rest = DEGREE, 3 if end_rest else 1  # control points fixed at each end
    if method not in METHODS:
        raise FitError(f"fit method must be one of {', '.join(METHODS)}, got {method!r}")
    m = len(pts)
    if m < p + 1:
        raise FitError(f"{m} via-points are too few for a degree-{p} fit: it needs at least {p + 1} "
                       f"(the start point and {p} G1 moves)")
    u = centripetal_params(pts)
    if params == "chord":
        u = chord_params(pts)
    if method == "interpolate":
        ext = np.concatenate([[0.0] * (rest - 1), u, [1.0] * (rest - 1)])
        knots = averaged_knots(ext, p)
        n = len(ext)
    else:
        if n_ctrl is None or not p + 1 <= n_ctrl <= m - 1:
            raise FitError(f"approximation of {m} via-points needs between {p + 1} and {m - 1} control points "
                           f"(fewer than the via-points; use interpolation for {m}), got {n_ctrl}")
        n = n_ctrl + (4 if end_rest else 0)
        knots = approximation_knots(u, n, p)
    ctrl = np.zeros((n, 3))
    ctrl[:rest], ctrl[n - rest:] = pts[0], pts[-1]
    inner = u[1:-1]
    B = basis_matrix(knots, p, inner)
    rhs = pts[1:-1] - B[:, :rest] @ ctrl[:rest] - B[:, n - rest:] @ ctrl[n - rest:]
    A = B[:, rest:n - rest]
    ctrl[rest:n - rest] = _solve(A, rhs, n)
    return Fit(ctrl, knots, u)


def _solve(A: np.ndarray, rhs: np.ndarray, n: int) -> np.ndarray:
    """The least-squares control points (square A: interpolation). An A with at least twice
    as many rows as columns (one control point per two via-points or fewer) is solved by the
    normal equations A^T A x = A^T b: A is banded (p + 1 entries a row), so A^T A is banded
    too and its Cholesky factor costs O(n p^2); on a thousand via-points the SVD (and a dense
    Cholesky under a loaded BLAS) took most of the fit's time. Where Cholesky fails or a pivot
    is tiny, and for any other A, the SVD solve decides; a rank-deficient A (a knot span
    holding too few via-points) is a FitError."""
    if A.shape[0] >= 2 * A.shape[1]:
        q = min(DEGREE, A.shape[1] - 1)  # bandwidth
        band = np.zeros((q + 1, A.shape[1]))  # upper form: band[q - d, j + d] = (A^T A)[j, j + d]
        for d in range(q + 1):
            band[q - d, d:] = np.einsum("ij,ij->j", A[:, :A.shape[1] - d], A[:, d:])
        try:
            factor = cholesky_banded(band)
            pivots = factor[q] ** 2
            if pivots.min() > SINGULAR * pivots.max():
                return cho_solve_banded((factor, False), np.einsum("ij,ik->jk", A, rhs))
        except np.linalg.LinAlgError:
            pass
    solution, _, rank, _ = np.linalg.lstsq(A, rhs, rcond=None)
    if rank < A.shape[1]:
        raise FitError(f"{n} control points give a singular fitting matrix (a knot span holds too few via-points): "
                       "use fewer control points, or interpolation")
    return solution
