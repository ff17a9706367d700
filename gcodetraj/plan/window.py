"""One rolling-horizon window with fixed piece durations: a convex QP in the control points.

With the durations fixed every constraint is linear in the control points:
- each piece is a clamped cubic B-spline in normalised time whose control points stay in the
  piece's tube (an octagon inscribed in the tube's circle, and 0..L along the chord);
- per-axis hull limits on the derivative control points (|c_v| <= v T, |c_a| <= a T^2,
  |c_j| <= j T^3) hold the limits for all t;
- the feed cap ||c_v|| <= F T is a polygon inscribed in the speed circle;
- consecutive pieces share their junction point and join with equal velocity and acceleration;
- the window starts in the committed state and ends at rest at its last chord end.
The objective is the jerk energy. The QP is built once per window size and called with new
numbers (HiGHS through casadi.conic).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import casadi as ca
import numpy as np

from gcodetraj.plan.pieces import Piece
from gcodetraj.spline.bspline import clamped_knots, derivative_operator

DEGREE = 3
# Solve against slightly tightened limits so that solver tolerances never cross the true ones.
LIMIT_MARGIN = 1e-6
OCTAGON = math.cos(math.pi / 8)
# Feed polygon: vertices on the speed circle at these angles from the chord (dense near 0).
FEED_ANGLES = np.deg2rad([0, 3, 8, 16, 30, 50, 75, 105, 140, 180])
FEED_OUT_OF_PLANE = 0.05  # share of F allowed across the turning plane


@dataclass(frozen=True)
class State:
    """Position, velocity and acceleration at a piece junction."""

    p: np.ndarray
    v: np.ndarray
    a: np.ndarray


@dataclass(frozen=True)
class PlannedPiece:
    ctrl: np.ndarray  # (n, 3)
    duration: float


@lru_cache(maxsize=None)
def operators(n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    knots = clamped_knots(DEGREE, n)
    return tuple(np.asarray(derivative_operator(knots, DEGREE, r)) for r in (1, 2, 3))


def _feed_facets() -> tuple[np.ndarray, np.ndarray]:
    """Facets (cos, sin) and offsets of the polygon inscribed in the unit circle."""
    ang = np.concatenate([FEED_ANGLES, -FEED_ANGLES[1:-1][::-1]])
    ang = np.sort(np.mod(ang, 2 * np.pi))
    nxt = np.roll(ang, -1)
    nxt[-1] += 2 * np.pi
    mid = 0.5 * (ang + nxt)
    return np.stack([np.cos(mid), np.sin(mid)], axis=1), np.cos(0.5 * (nxt - ang))


FACETS, FACET_OFFSETS = _feed_facets()


def frames(pieces: list[Piece]) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """(d, m1, m2) per piece: chord direction, in-plane normal towards the turn, binormal."""
    out = []
    for k, p in enumerate(pieces):
        d = p.direction
        ref = None
        for q in (pieces[k + 1] if k + 1 < len(pieces) else None, pieces[k - 1] if k else None):
            if q is not None:
                w = q.direction - (q.direction @ d) * d
                if np.linalg.norm(w) > 1e-9:
                    ref = w
                    break
        if ref is None:
            axis = np.eye(3)[int(np.argmin(np.abs(d)))]
            ref = axis - (axis @ d) * d
        m1 = ref / np.linalg.norm(ref)
        out.append((d, m1, np.cross(d, m1)))
    return out


class WindowQP:
    """The QP of a window of ``w`` pieces with ``n`` control points each."""

    def __init__(self, w: int, n: int):
        self.w, self.n = w, n
        self.d1, self.d2, self.d3 = operators(n)
        self.npts = w * (n - 1) + 1
        self.nx = 3 * self.npts
        rows, cols = self._template()
        self.nrows = int(rows.max()) + 1
        self.a_key, self.a_inv, a_sp = self._pattern(rows, cols, self.nrows, self.nx)
        hr, hc = self._hessian_template()
        self.h_key, self.h_inv, h_sp = self._pattern(hr, hc, self.nx, self.nx)
        self.solver = ca.conic(
            "window", "highs", {"h": h_sp, "a": a_sp},
            {"error_on_fail": False, "highs": {"output_flag": False, "threads": 1}},
        )

    # -- index helpers -------------------------------------------------------------------
    def point(self, k: int, i: int) -> int:
        return k * (self.n - 1) + i

    def var(self, k: int, i, axis) -> np.ndarray:
        return 3 * (k * (self.n - 1) + np.asarray(i)) + np.asarray(axis)

    @staticmethod
    def _pattern(rows, cols, nrows, ncols):
        """Merged (row, col) entries in column-major order, as casadi stores nonzeros."""
        key = cols.astype(np.int64) * nrows + rows
        uniq, inv = np.unique(key, return_inverse=True)
        sp = ca.Sparsity.triplet(nrows, ncols, (uniq % nrows).tolist(), (uniq // nrows).tolist())
        return uniq, inv, sp

    # -- structure -------------------------------------------------------------------------
    def _blocks(self):
        """Yield (kind, k, row_count, var_index_matrix) in a fixed order; shared by template and values."""
        n = self.n
        pts = np.arange(n)
        for k in range(self.w):
            idx = np.stack([self.var(k, pts, ax) for ax in range(3)], axis=1)  # (n, 3)
            yield "tube", k, 5 * n, idx
            for r, op in ((1, self.d1), (2, self.d2), (3, self.d3)):
                yield f"lim{r}", k, 3 * op.shape[0], idx
            yield "feed", k, (n - 1) * (len(FACETS) + 2), idx
            yield "rest", k, 6, idx
            if k + 1 < self.w:
                nxt = np.stack([self.var(k + 1, pts, ax) for ax in range(3)], axis=1)
                yield "join", k, 6, np.concatenate([idx, nxt], axis=0)

    def _template(self):
        rows, cols = [], []
        base = 0
        for kind, k, count, idx in self._blocks():
            r, c = self._block_pattern(kind, idx)
            rows.append(r + base)
            cols.append(c)
            base += count
        return np.concatenate(rows), np.concatenate(cols)

    def _block_pattern(self, kind, idx):
        n = self.n
        if kind == "tube":  # 5 rows per point, each touching the point's 3 coordinates
            r = np.repeat(np.arange(5 * n), 3)
            c = np.repeat(idx, 5, axis=0).reshape(-1)
            return r, c
        if kind.startswith("lim"):
            op = (self.d1, self.d2, self.d3)[int(kind[3]) - 1]
            m = op.shape[0]
            r = np.repeat(np.arange(3 * m), n)
            c = np.concatenate([idx[:, ax] for ax in range(3) for _ in range(m)])
            return r, c
        if kind == "feed":  # velocity control point j touches points j and j+1 only
            nf = len(FACETS) + 2
            r = np.repeat(np.arange((n - 1) * nf), 6)
            c = np.concatenate([np.tile(idx[j:j + 2].reshape(-1), nf) for j in range(n - 1)])
            return r, c
        if kind == "rest":  # velocity and acceleration at the piece end, per axis
            r = np.repeat(np.arange(6), n)
            c = np.concatenate([idx[:, ax] for _ in range(2) for ax in range(3)])
            return r, c
        # join: velocity and acceleration continuity, per axis, over both pieces' points
        r = np.repeat(np.arange(6), 2 * n)
        c = np.concatenate([idx[:, ax] for _ in range(2) for ax in range(3)])
        return r, c

    def _hessian_template(self):
        rows, cols = [], []
        pts = np.arange(self.n)
        for k in range(self.w):
            for ax in range(3):
                v = self.var(k, pts, ax)
                rows.append(np.repeat(v, self.n))
                cols.append(np.tile(v, self.n))
        return np.concatenate(rows), np.concatenate(cols)

    # -- numbers -----------------------------------------------------------------------------
    def solve(self, pieces, durations, start: State, limits, stops) -> list[PlannedPiece] | None:
        """Control points for the window, or None if the solver finds no feasible point."""
        vmax, amax, jmax = limits
        n, w = self.n, self.w
        origin = start.p
        T = np.asarray(durations, dtype=float)
        fr = frames(pieces)
        vals, lo, hi = [], [], []
        inf = np.inf
        shrink = 1.0 - LIMIT_MARGIN
        for kind, k, count, idx in self._blocks():
            p = pieces[k]
            d, m1, m2 = fr[k]
            if kind == "tube":
                dirs = [d, m1, (m1 + m2) / math.sqrt(2), m2, (m2 - m1) / math.sqrt(2)]
                coef = np.stack(dirs)  # (5, 3)
                vals.append(np.tile(coef.reshape(-1), n))
                off = coef @ (p.a - origin)
                h = OCTAGON * p.radius
                lo.append(np.tile(off + np.array([0, -h, -h, -h, -h]), n))
                hi.append(np.tile(off + np.array([p.length, h, h, h, h]), n))
            elif kind.startswith("lim"):
                r = int(kind[3])
                op = (self.d1, self.d2, self.d3)[r - 1]
                lim = (vmax, amax, jmax)[r - 1] * shrink * T[k] ** r
                vals.append(np.tile(op.reshape(-1), 3))
                bound = np.repeat(lim, op.shape[0])
                lo.append(-bound)
                hi.append(bound)
            elif kind == "feed":
                nf = len(FACETS) + 2
                active = math.isfinite(p.feed)
                dirs = np.concatenate([FACETS[:, :1] * d + FACETS[:, 1:] * m1, [m2, -m2]])  # (nf, 3)
                # row (j, f): D1[j, j] dirs[f] . Q_j + D1[j, j+1] dirs[f] . Q_j+1
                pair = np.stack([np.diag(self.d1), np.diag(self.d1, 1)], axis=1)  # (n-1, 2)
                vals.append(np.einsum("jp,fx->jfpx", pair, dirs).reshape(-1))
                radius = p.feed * T[k] * math.sqrt(1.0 - FEED_OUT_OF_PLANE ** 2) * shrink
                offs = np.concatenate([FACET_OFFSETS * radius, [FEED_OUT_OF_PLANE * p.feed * T[k] * shrink] * 2])
                lo.append(np.full((n - 1) * nf, -inf))
                hi.append(np.tile(offs, n - 1) if active else np.full((n - 1) * nf, inf))
            elif kind == "rest":
                vals.append(np.concatenate([self.d1[-1]] * 3 + [self.d2[-1]] * 3))
                fixed = stops[k] or k == w - 1
                lo.append(np.zeros(6) if fixed else np.full(6, -inf))
                hi.append(np.zeros(6) if fixed else np.full(6, inf))
            else:  # join
                t0, t1 = T[k], T[k + 1]
                vrow = np.concatenate([t1 * self.d1[-1], -t0 * self.d1[0]])
                arow = np.concatenate([t1 * t1 * self.d2[-1], -t0 * t0 * self.d2[0]])
                vals.append(np.concatenate([vrow] * 3 + [arow] * 3))
                lo.append(np.zeros(6))
                hi.append(np.zeros(6))
        a_nz = np.bincount(self.a_inv, weights=np.concatenate(vals), minlength=len(self.a_key))
        # jerk energy ~ sum_k ||D3 P_k||^2 / T_k^5, normalised
        wts = T ** -5.0
        wts = wts / wts.mean()
        hv = []
        g3 = self.d3.T @ self.d3
        for k in range(w):
            for _ax in range(3):
                hv.append(2.0 * wts[k] * g3.reshape(-1))
        h_nz = np.bincount(self.h_inv, weights=np.concatenate(hv), minlength=len(self.h_key))
        lbx, ubx = self._variable_bounds(pieces, T, start, stops)
        res = self.solver(
            h=ca.DM(self.solver.sparsity_in("h"), h_nz),
            g=np.zeros(self.nx),
            a=ca.DM(self.solver.sparsity_in("a"), a_nz),
            lba=np.concatenate(lo), uba=np.concatenate(hi), lbx=lbx, ubx=ubx,
        )
        if not self.solver.stats().get("success", False):
            return None
        x = np.asarray(res["x"]).reshape(-1, 3) + origin
        return [PlannedPiece(x[k * (n - 1): k * (n - 1) + n].copy(), float(T[k])) for k in range(w)]

    def _variable_bounds(self, pieces, T, start: State, stops):
        lbx = np.full(self.nx, -np.inf)
        ubx = np.full(self.nx, np.inf)
        head = start_points(start, T[0], self.n) - start.p
        for i in range(3):
            sl = slice(3 * i, 3 * i + 3)
            lbx[sl] = ubx[sl] = head[i]
        for k, p in enumerate(pieces):
            if stops[k] or k == self.w - 1:
                sl = slice(3 * self.point(k, self.n - 1), 3 * self.point(k, self.n - 1) + 3)
                lbx[sl] = ubx[sl] = p.b - start.p
        return lbx, ubx


def start_points(state: State, duration: float, n: int) -> np.ndarray:
    """The first three control points that give exactly this position, velocity and acceleration."""
    d1, d2, _ = operators(n)
    p0 = state.p
    # The first rows of D1 and D2 touch only the first two and three points: solve in order.
    c10, c11 = d1[0, 0], d1[0, 1]
    p1 = (state.v * duration - c10 * p0) / c11
    c20, c21, c22 = d2[0, 0], d2[0, 1], d2[0, 2]
    p2 = (state.a * duration * duration - c20 * p0 - c21 * p1) / c22
    return np.stack([p0, p1, p2])


@lru_cache(maxsize=None)
def window_qp(w: int, n: int) -> WindowQP:
    return WindowQP(w, n)
