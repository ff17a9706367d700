"""Exact mode: from alpha(w) to a trajectory piece in time, evaluated exactly at any t.

t(w) = int_0^w dw / sqrt(alpha), alpha > 0 (exact_path.py). In the first and last spans the
integral is taken in z with w = z^2 / h (resp. 1 - (1 - z)^2 / h), smooth also if alpha ~ w;
every span is cut into cells with Gauss-Legendre on each, so t is accurate to rounding. At a
sample time the cell is found in the cumulative table and z by safeguarded Newton (dt/dz is
known exactly). Then with w' = sqrt(alpha), w'' = beta, w''' = gamma sqrt(alpha) the chain rule
gives p, v, a, j from the path's own derivatives: the position lies on the programmed path.
"""

from __future__ import annotations

import numpy as np

from gcodetraj.plan.exact_nlp import operators
from gcodetraj.plan.exact_path import SmoothPath
from gcodetraj.spline.bspline import nonzero_basis

CELLS = 16  # cells per span
GL = 12  # Gauss-Legendre points per cell
NEWTON = 30


class PathPiece:
    """A rest-to-rest motion along a SmoothPath: ``duration``, ``line_marks``, ``evaluate``."""

    degree = None  # not a B-spline piece (see trajectory.py)

    def __init__(self, path: SmoothPath, alpha: np.ndarray):
        self.path = path
        self.alpha = np.asarray(alpha, dtype=float)
        self.n_spans = len(alpha) - 3
        self.knots, db, dg = operators(self.n_spans)
        self.beta_c, self.gamma_c = db @ self.alpha, dg @ self.alpha
        h = 1.0 / self.n_spans
        self.h = h
        self.z_nodes = np.linspace(0.0, 1.0, self.n_spans * CELLS + 1)
        xg, wg = np.polynomial.legendre.leggauss(GL)
        self._xg, self._wg = 0.5 * (xg + 1.0), 0.5 * wg
        a, b = self.z_nodes[:-1], self.z_nodes[1:]
        self.t_nodes = np.concatenate([[0.0], np.cumsum(self._integral(a, b))])
        self.duration = float(self.t_nodes[-1])
        if not (np.isfinite(self.duration) and self.duration > 0):
            raise ValueError(f"motion time {self.duration} is not finite and positive")
        self.line_marks = self._line_marks()

    # --- the states in w -------------------------------------------------------------
    def states(self, w: np.ndarray):
        """alpha, beta, gamma at w."""
        out = []
        for r, c in enumerate((self.alpha, self.beta_c, self.gamma_c)):
            first, vals = nonzero_basis(self.knots[r:len(self.knots) - r], 3 - r, w)
            out.append(np.einsum("ij,ij->i", vals, c[first[:, None] + np.arange(4 - r)]))
        out[0] = np.maximum(out[0], 0.0)
        return out

    # --- the z variable -------------------------------------------------------------
    def w_of_z(self, z):
        h = self.h
        z = np.asarray(z, dtype=float)
        w = np.where(z < h, z * z / h, np.where(z > 1.0 - h, 1.0 - (1.0 - z) ** 2 / h, z))
        dw = np.where(z < h, 2.0 * z / h, np.where(z > 1.0 - h, 2.0 * (1.0 - z) / h, 1.0))
        return np.clip(w, 0.0, 1.0), dw

    def z_of_w(self, w):
        h = self.h
        w = np.asarray(w, dtype=float)
        return np.where(w < h, np.sqrt(np.maximum(w, 0.0) * h),
                        np.where(w > 1.0 - h, 1.0 - np.sqrt(np.maximum(1.0 - w, 0.0) * h), w))

    def _rate(self, z):
        """dt/dz (positive inside; the limit at the ends is finite but never evaluated)."""
        w, dw = self.w_of_z(z)
        a = self.states(np.ravel(w))[0].reshape(np.shape(z))
        with np.errstate(divide="ignore", invalid="ignore"):
            return dw / np.sqrt(a)

    def _integral(self, a, b):
        """int_a^b dt/dz dz for arrays a, b inside one cell each."""
        z = a[:, None] + (b - a)[:, None] * self._xg
        return (b - a) * (self._rate(z) @ self._wg)

    def time_of_z(self, z):
        z = np.atleast_1d(np.asarray(z, dtype=float))
        cell = np.clip(np.searchsorted(self.z_nodes, z, side="right") - 1, 0, len(self.z_nodes) - 2)
        return self.t_nodes[cell] + self._integral(self.z_nodes[cell], z)

    def z_of_time(self, t):
        t = np.atleast_1d(np.asarray(t, dtype=float))
        cell = np.clip(np.searchsorted(self.t_nodes, t, side="right") - 1, 0, len(self.z_nodes) - 2)
        lo, hi = self.z_nodes[cell].copy(), self.z_nodes[cell + 1].copy()
        t0, t1 = self.t_nodes[cell], self.t_nodes[cell + 1]
        z = lo + (hi - lo) * np.clip((t - t0) / (t1 - t0), 0.0, 1.0)
        base = self.z_nodes[cell]
        for _ in range(NEWTON):
            f = t0 + self._integral(base, z) - t
            lo, hi = np.where(f < 0, z, lo), np.where(f < 0, hi, z)
            with np.errstate(divide="ignore", invalid="ignore"):  # dt/dz = 0 at the very ends
                step = z - f / self._rate(z)
            bad = ~((step >= lo) & (step <= hi))
            new = np.where(bad, 0.5 * (lo + hi), step)
            z = new
            if np.all(np.abs(f) <= 1e-15 * max(self.duration, 1.0)):
                break
        z[t <= 0.0] = 0.0
        z[t >= self.duration * (1.0 - 1e-14)] = 1.0  # the end, up to the rounding of piece offsets
        return z

    # --- evaluation ------------------------------------------------------------------
    def evaluate(self, t_local) -> np.ndarray:
        """(4, n, 3): position, velocity, acceleration, jerk at local times t (exact chain rule)."""
        z = self.z_of_time(t_local)
        w, _ = self.w_of_z(z)
        w[z <= 0.0], w[z >= 1.0] = 0.0, 1.0
        al, be, ga = self.states(w)
        wd = np.sqrt(al)[:, None]
        be, ga, al = be[:, None], ga[:, None], al[:, None]
        s0, s1, s2, s3 = self.path.derivatives(w)
        return np.stack([s0, s1 * wd, s2 * al + s1 * be, wd * (s3 * al + 3.0 * s2 * be + s1 * ga)])

    def _line_marks(self) -> tuple[tuple[float, int], ...]:
        return self.marks_at(self.path.breaks[:-1], [s.seg.line for s in self.path.subs])

    def marks_at(self, u, lines) -> tuple[tuple[float, int], ...]:
        """(tau, line) from where the path parameter passes each u[i] (increasing, u[0] = 0)
        on, in force while the line changes; all at once (a fitted run of CAM moves has
        thousands: one by one they took most of its planning time)."""
        new = [i for i in range(1, len(lines)) if lines[i] != lines[i - 1]]
        if not new:
            return ((0.0, lines[0]),)
        w = self.path.ease.inverse(np.asarray(u, dtype=float)[new])
        tau = np.minimum(np.maximum.accumulate(np.maximum(self.time_of_z(self.z_of_w(w)) / self.duration, 0.0)), 1.0)
        return ((0.0, lines[0]),) + tuple((float(t), lines[i]) for t, i in zip(tau, new))
