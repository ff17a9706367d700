"""One rolling-horizon window with fixed piece durations: a linear program in the control points.

With the durations fixed every constraint is linear in the control points:
- each piece is a clamped cubic B-spline in normalised time whose control points stay in the
  piece's tube (an octagon inscribed in the tube's circle, and 0..L along the chord), or for an
  arc piece in the regions of the knot spans they shape (arc_regions.py);
- per-axis hull limits on the derivative control points (|c_v| <= v T, |c_a| <= a T^2,
  |c_j| <= j T^3) hold the limits for all t;
- the feed cap ||c_v|| <= F T is a polygon inscribed in the speed circle, where the axis
  limits do not imply it already;
- consecutive pieces share their junction point and join with equal velocity and acceleration;
- the window starts in the committed state and ends at rest at its last chord end.
It is a feasibility LP (the time is in the durations, searched outside): HiGHS through
casadi.conic, built once per window size and called with new numbers. Its timed variant (one
more variable per piece, the relative change of its duration) is the sequential-LP step that
shortens the durations themselves (WindowLP.step).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import casadi as ca
import numpy as np

from gcodetraj.plan.pieces import ArcPiece, TubeChord
from gcodetraj.spline.bspline import clamped_knots, derivative_operator

DEGREE = 3
# Solve against slightly tightened limits and tubes so that solver tolerances never cross the true ones.
LIMIT_MARGIN = 1e-6
OCTAGON = math.cos(math.pi / 8)
# Rows are scaled here, so HiGHS's own scaling only slows it down. An iteration cap (not a time
# limit, which would make output machine-dependent) ends the rare hard solves; they count as
# failed and the duration search moves on.
HIGHS_OPTIONS = {"output_flag": False, "threads": 1, "simplex_scale_strategy": 0,
                 "simplex_iteration_limit": 1000}
# A junction point within JUNCTION*r along and across the chord end is within r of the vertex,
# so the programmed corner is never cut by more than the tolerance.
JUNCTION = math.sqrt(0.5)
# Share of the tube the middle control points of a long line's middle part (pieces._split_lines)
# may use: the blends at the line's ends, its other parts, need the room; its middle does not.
STRAIGHT_BAND = 0.05
# Feed polygon in the turning plane: vertices on the speed circle at these angles from the chord.
FEED_ANGLES = np.deg2rad([0, 4, 12, 30, 60, 100, 140, 180])
FEED_OUT_OF_PLANE = 0.05  # share of F allowed across the turning plane


@dataclass(frozen=True)
class State:
    """Position, velocity and acceleration at a piece junction."""

    p: np.ndarray
    v: np.ndarray
    a: np.ndarray


@dataclass(frozen=True)
class ChordSpline:
    """The planned motion along one TubeChord: a clamped cubic B-spline in normalised time."""

    ctrl: np.ndarray  # (n, 3)
    duration: float


@lru_cache(maxsize=None)
def operators(n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    knots = clamped_knots(DEGREE, n)
    return tuple(np.asarray(derivative_operator(knots, DEGREE, r)) for r in (1, 2, 3))


@lru_cache(maxsize=None)
def _band(n: int, r: int) -> np.ndarray:
    """(n - r, r + 1): the points each r-th derivative control point depends on (j .. j + r)."""
    return np.arange(n - r)[:, None] + np.arange(r + 1)


@lru_cache(maxsize=None)
def banded(n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``operators(n)`` by bands: row j of the r-th derivative operator at points j .. j + r, (n - r, r + 1)."""
    return tuple(op[np.arange(n - r)[:, None], _band(n, r)] for r, op in enumerate(operators(n), 1))


def _feed_facets() -> tuple[np.ndarray, np.ndarray]:
    """Facet normals (cos, sin) and offsets of the polygon inscribed in the unit circle."""
    ang = np.concatenate([FEED_ANGLES, -FEED_ANGLES[1:-1][::-1]])
    ang = np.sort(np.mod(ang, 2 * np.pi))
    nxt = np.roll(ang, -1)
    nxt[-1] += 2 * np.pi
    mid = 0.5 * (ang + nxt)
    return np.stack([np.cos(mid), np.sin(mid)], axis=1), np.cos(0.5 * (nxt - ang))


FACETS, FACET_OFFSETS = _feed_facets()


# How far along the run frames looks for the turn a piece's in-plane normal points to.
FRAME_REACH = 4


def frames(pieces: list[TubeChord]) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """(d, m1, m2) per piece of a run: chord direction, in-plane normal towards the nearest
    turn (the next piece's, else the previous one's, then further out), binormal. Taken over the
    whole run, not per window: a piece keeps its tube rows from window to window, so the tail
    a window commits to stays feasible in the next (the parts of a split line have collinear
    neighbours, and a window's first part once got its normal from an axis, out of its plane)."""
    out = []
    for k, p in enumerate(pieces):
        d = p.direction
        ref = _nearest_turn(pieces, k)
        if ref is None and any(p.flat):  # a straight planar stretch: the normal in its plane
            ref = np.cross(np.eye(3)[int(np.argmax(p.flat))], d)
        elif ref is None:
            axis = np.eye(3)[int(np.argmin(np.abs(d)))]
            ref = axis - (axis @ d) * d
        m1 = ref / np.linalg.norm(ref)
        out.append((d, m1, np.cross(d, m1)))
    return out


def _nearest_turn(pieces: list[TubeChord], k: int) -> np.ndarray | None:
    """The part of the nearest non-collinear neighbour's direction across piece k's (the next
    piece first, then the previous, then further out, FRAME_REACH each way); None if none."""
    d = pieces[k].direction
    for step in range(1, FRAME_REACH + 1):
        for j in (k + step, k - step):
            if 0 <= j < len(pieces):
                w = pieces[j].direction - (pieces[j].direction @ d) * d
                if np.linalg.norm(w) > 1e-9:
                    return w
    return None


class Geometry:
    """A window's numbers that do not depend on the durations, shared by all of its solves
    (for one list of pieces, one start point and one list of control-point counts); ``frames``:
    the window's slice of its run's frames."""

    def __init__(self, frames: list):
        self.frames = frames
        self.tubes: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}


class WindowRows:
    """The rows of a window whose piece k has ``ns[k]`` control points (consecutive pieces share
    their junction point; x holds them relative to the window's start point, three coordinates
    each); ``feeds[k]``: feed rows; ``regions[k]``: for an arc piece its region rows per
    control point, else 0 (tube rows). ``timed``: one more variable per piece, its relative
    change of duration (WindowLP.step). The LP and the polish NLP (polish.py) share them."""

    def __init__(self, ns: tuple[int, ...], feeds: tuple[bool, ...], regions: tuple[int, ...], timed: bool = False):
        self.ns, self.feeds, self.regions, self.w, self.timed = ns, feeds, regions, len(ns), timed
        self.first = np.concatenate([[0], np.cumsum(np.array(ns) - 1)])  # first point of each piece
        self.n_points = 3 * (int(self.first[-1]) + 1)
        self.nx = self.n_points + (self.w if timed else 0)

    def points(self, k: int) -> np.ndarray:
        """Variable indices of piece k's control points; shape (n_k, 3)."""
        pts = self.first[k] + np.arange(self.ns[k])
        return 3 * pts[:, None] + np.arange(3)

    def shape_rows(self, pieces, k: int, origin, frame, lean: bool = False):
        """Piece k's tube or region rows, which do not depend on the durations: (values, columns,
        lower, upper), a row per column-index row, each over the point's 3 coordinates. ``lean``:
        without the three rows of a planar tube that its pinned binormal makes redundant (the
        LP keeps its fixed layout of five)."""
        kind = "region" if self.regions[k] else "tube"
        if kind == "region":
            vals, lo, hi = _region_rows(pieces[k], self.ns[k], origin)
            return vals, self.block_columns(kind, k, self.points(k)), lo, hi
        vals, lo, hi = self._tube_rows(pieces, k, origin, frame)
        cols = self.block_columns(kind, k, self.points(k))
        if lean and planar_tube(pieces[k], frame):  # rows 2-4 lean on the pinned m2: implied by row 1
            keep = np.tile([True, True, False, False, False], self.ns[k])
            return vals.reshape(-1, 3)[keep].reshape(-1), cols[keep], lo[keep], hi[keep]
        return vals, cols, lo, hi

    # -- structure -------------------------------------------------------------------------
    def _blocks(self):
        """Yield (kind, k, row_count, var_index_matrix) in a fixed order; shared by template and values."""
        sides = 2 if self.timed else 1  # timed: a limit row per side, each with its own sigma term
        for k, n in enumerate(self.ns):
            idx = self.points(k)
            if self.regions[k]:
                yield "region", k, self.regions[k] * n, idx
            else:
                yield "tube", k, 5 * n, idx
            for r in (1, 2, 3):
                yield f"lim{r}", k, sides * 3 * (n - r), idx
            if self.feeds[k]:
                yield "feed", k, (n - 1) * (len(FACETS) + 2), idx
            yield "rest", k, 6, idx
            if k + 1 < self.w:
                yield "join", k, 6, np.concatenate([idx, self.points(k + 1)], axis=0)

    def block_columns(self, kind, k, idx) -> np.ndarray:
        """(rows, width): the variables each row of the block touches, in the order of its values."""
        n = self.ns[k]
        sigma = self.n_points + k
        if kind in ("tube", "region"):  # rows per point, each touching the point's 3 coordinates
            return np.repeat(idx, 5 if kind == "tube" else self.regions[k], axis=0)
        if kind.startswith("lim"):  # per axis, each derivative control point over the r + 1 points it depends on
            r = int(kind[3])
            c = np.concatenate([idx[_band(n, r), ax] for ax in range(3)])
            m = n - r
            if self.timed:
                c = np.tile(np.hstack([c, np.full((3 * m, 1), sigma)]), (2, 1))
            return c
        if kind == "feed":  # velocity control point j touches points j and j+1 only
            c = np.repeat(np.stack([idx[j:j + 2].reshape(-1) for j in range(n - 1)]), len(FACETS) + 2, axis=0)
            return np.hstack([c, np.full((len(c), 1), sigma)]) if self.timed else c
        # rest (velocity and acceleration at the piece end) and join (their continuity), per axis
        c = np.stack([idx[:, ax] for _ in range(2) for ax in range(3)])
        if kind == "join" and self.timed:
            c = np.hstack([c, np.full((6, 1), sigma), np.full((6, 1), sigma + 1)])
        return c

    def _tube_rows(self, pieces, k: int, origin, frame):
        """Piece k's tube rows: coefficients, lower and upper bounds."""
        p = pieces[k]
        n = self.ns[k]
        shrink = 1.0 - LIMIT_MARGIN
        d, m1, m2 = frame
        coef = np.stack([d, m1, (m1 + m2) / math.sqrt(2), m2, (m2 - m1) / math.sqrt(2)])
        off = coef @ (p.a - origin)
        # In a planar stretch m2 is pinned (flat axes), so the cross-section is the
        # segment |m1| <= r, not an octagon: the full radius is usable.
        planar = planar_tube(p, frame)
        octagon = 1.0 if planar else OCTAGON
        h = octagon * p.radius * shrink
        low = np.tile(off + np.array([0, -h, -h, -h, -h]), (n, 1))
        high = np.tile(off + np.array([p.length, h, h, h, h]), (n, 1))
        if planar and p.bulge is not None:  # an arc chord: more room on the arc's side
            side = float(p.bulge @ m1)  # m1 is +-bulge in the arc's plane
            if abs(abs(side) - 1) < 1e-9:
                wide = p.bulge_room * shrink
                if side > 0:
                    high[:, 1] = off[1] + wide
                else:
                    low[:, 1] = off[1] - wide
        if p.straight and n > 6:  # the middle of a long line stays on it
            inner = STRAIGHT_BAND * h
            low[3:n - 3, 1:] = np.maximum(low[3:n - 3, 1:], off[1:] - inner)
            high[3:n - 3, 1:] = np.minimum(high[3:n - 3, 1:], off[1:] + inner)
        if k + 1 < self.w:  # the junction lies on the curve: keep it within reach of the vertex
            r = JUNCTION * min(p.radius, pieces[k + 1].radius) * shrink
            low[-1] = off + np.array([p.length - r] + [-octagon * r] * 4)
            high[-1] = off + np.array([p.length] + [octagon * r] * 4)
        return np.tile(coef.reshape(-1), n), low.reshape(-1), high.reshape(-1)

    def variable_bounds(self, pieces, T, start: State, stops):
        lbx = np.full(self.nx, -np.inf)
        ubx = np.full(self.nx, np.inf)
        for k, p in enumerate(pieces):  # planar stretches keep their out-of-plane coordinate
            for ax in np.flatnonzero(p.flat):
                pts = self.points(k)[:, ax]
                lbx[pts] = ubx[pts] = p.a[ax] - start.p[ax]
        head = start_points(start, T[0], self.ns[0]) - start.p
        lbx[:9] = ubx[:9] = head.reshape(-1)
        for k, p in enumerate(pieces):
            if stops[k] or k == self.w - 1:
                end = self.points(k)[-1]
                lbx[end] = ubx[end] = p.b - start.p
        return lbx, ubx


class WindowLP(WindowRows):
    """The LP of a window (see WindowRows).

    ``timed``: the durations move too, one variable sigma_k = dT_k / T_k per piece (the
    sequential LP step of section 2 of docs/METHOD.md, see ``step``); otherwise they are fixed
    and the LP only asks whether control points exist (``solve``)."""

    def __init__(self, ns: tuple[int, ...], feeds: tuple[bool, ...], regions: tuple[int, ...], timed: bool = False):
        super().__init__(ns, feeds, regions, timed)
        rows, cols = [], []
        base = 0
        for kind, k, count, idx in self._blocks():
            c = self.block_columns(kind, k, idx)
            rows.append(np.repeat(np.arange(count), c.shape[1]) + base)
            cols.append(c.reshape(-1))
            base += count
        rows, cols = np.concatenate(rows), np.concatenate(cols)
        # merged (row, col) entries in column-major order, as casadi stores nonzeros
        key = cols.astype(np.int64) * base + rows
        uniq, self.a_inv = np.unique(key, return_inverse=True)
        self.a_nnz = len(uniq)
        sp = ca.Sparsity.triplet(base, self.nx, (uniq % base).tolist(), (uniq // base).tolist())
        self.solver = ca.conic(
            "window", "highs", {"h": ca.Sparsity(self.nx, self.nx), "a": sp},
            {"error_on_fail": False, "highs": HIGHS_OPTIONS},
        )

    # -- numbers -----------------------------------------------------------------------------
    def solve(self, pieces, durations, start: State, limits, stops, geo: Geometry) -> list[ChordSpline] | None:
        """Control points for the window, or None if the solver finds no feasible point."""
        T = np.asarray(durations, dtype=float)
        x = self._run(pieces, T, None, start, limits, stops, geo, np.zeros(self.nx), self.variable_bounds(pieces, T, start, stops))
        if x is None:
            return None
        x = x[:self.n_points].reshape(-1, 3) + start.p
        return [ChordSpline(x[self.first[k]: self.first[k] + self.ns[k]].copy(), float(T[k])) for k in range(self.w)]

    def step(self, pieces, sol: list[ChordSpline], start: State, limits, geo: Geometry,
             free_first: bool, reach: float) -> np.ndarray | None:
        """One sequential-LP step from the feasible plan ``sol``: the durations that minimise the
        window's time with every constraint linearised there, |dT_k / T_k| <= reach.

        The hull limits lim T^r are convex in T, so their tangents lie below them: a step is
        never optimistic about them. The joins (v and a equal across a junction) are bilinear in
        the control points and 1/T, so their linearisation is only first-order right: the caller
        solves the fixed-duration LP again at the new durations (``solve``) and keeps the step
        only if that is feasible and passes the exact check."""
        T = np.array([s.duration for s in sol])
        x0 = np.concatenate([s.ctrl[:-1] for s in sol[:-1]] + [sol[-1].ctrl]) - start.p
        lbx, ubx = self.variable_bounds(pieces, T, start, [False] * self.w)
        lbx[self.n_points:] = -reach
        ubx[self.n_points:] = reach
        if not free_first:
            lbx[self.n_points] = ubx[self.n_points] = 0.0
        g = np.zeros(self.nx)
        g[self.n_points:] = T / T.sum()  # the window's time, sum(T sigma), scaled to ~1
        x = self._run(pieces, T, x0.reshape(-1), start, limits, [False] * self.w, geo, g, (lbx, ubx))
        return None if x is None else T * (1.0 + x[self.n_points:])

    def _run(self, pieces, T, x0, start, limits, stops, geo, g, bounds):
        """Fill the rows for durations T (linearised at control points x0 when timed) and solve."""
        vmax, amax, jmax = limits
        w = self.w
        origin = start.p
        fr = geo.frames
        vals, lo, hi = [], [], []
        shrink = 1.0 - LIMIT_MARGIN
        for kind, k, count, idx in self._blocks():
            p = pieces[k]
            n = self.ns[k]
            d1, d2, d3 = operators(n)
            d, m1, m2 = fr[k]
            if kind in ("tube", "region"):  # independent of the durations: once per window
                if k not in geo.tubes:
                    geo.tubes[k] = (self._tube_rows(pieces, k, origin, fr[k]) if kind == "tube"
                                    else _region_rows(p, n, origin))
                tv, tl, th = geo.tubes[k]
                vals.append(tv)
                lo.append(tl)
                hi.append(th)
            elif kind.startswith("lim"):  # rows scaled to bounds of +-1 for the solver
                r = int(kind[3])
                op = banded(n)[r - 1]
                lim = (vmax, amax, jmax)[r - 1] * T[k] ** r
                rows = (op[None] / lim[:, None, None]).reshape(-1, r + 1)
                m = len(rows)
                if self.timed:  # |D P| <= lim T^r (1 + r sigma), the tangent of (1 + sigma)^r
                    vals.append(np.concatenate([np.hstack([rows, np.full((m, 1), -r)]),
                                                np.hstack([rows, np.full((m, 1), r)])]).reshape(-1))
                    lo.append(np.concatenate([np.full(m, -np.inf), np.full(m, -shrink)]))
                    hi.append(np.concatenate([np.full(m, shrink), np.full(m, np.inf)]))
                else:
                    vals.append(rows.reshape(-1))
                    lo.append(np.full(m, -shrink))
                    hi.append(np.full(m, shrink))
            elif kind == "feed":
                rows, offs = feed_rows(p, n, fr[k], T[k], shrink)
                if self.timed:  # linear in T: the offsets grow with (1 + sigma)
                    rows = np.hstack([rows, -offs[:, None]])
                vals.append(rows.reshape(-1))
                lo.append(np.full(len(offs), -np.inf))
                hi.append(offs)
            elif kind == "rest":
                vals.append(np.concatenate([d1[-1]] * 3 + [d2[-1]] * 3))
                fixed = stops[k] or k == w - 1
                lo.append(np.zeros(6) if fixed else np.full(6, -np.inf))
                hi.append(np.zeros(6) if fixed else np.full(6, np.inf))
            else:  # join: equal velocity and acceleration, scaled by the limits
                e1, e2, _ = operators(self.ns[k + 1])
                t0, t1 = T[k], T[k + 1]
                # In control-point units (mm): the solver's tolerance then moves the next
                # piece's start points by ~1e-7 mm, however long the pieces (F1 takes minutes).
                tau = min(t0, t1)
                vrow = np.concatenate([d1[-1] / t0, -e1[0] / t1]) * tau
                arow = np.concatenate([d2[-1] / t0 ** 2, -e2[0] / t1 ** 2]) * tau ** 2
                rows = np.stack([vrow] * 3 + [arow] * 3)
                if self.timed:  # v/(1 + sigma) ~ v (1 - sigma), a/(1 + sigma)^2 ~ a (1 - 2 sigma)
                    pts = x0.reshape(-1, 3)[self.first[k]: self.first[k] + n]
                    v0, a0 = d1[-1] @ pts / t0, d2[-1] @ pts / t0 ** 2
                    coef = np.concatenate([v0 * tau, 2 * a0 * tau ** 2])[:, None]
                    rows = np.hstack([rows, -coef, coef])
                vals.append(rows.reshape(-1))
                lo.append(np.zeros(6))
                hi.append(np.zeros(6))
        a_nz = np.bincount(self.a_inv, weights=np.concatenate(vals), minlength=self.a_nnz)
        lbx, ubx = bounds
        res = self.solver(
            g=g,
            a=ca.DM(self.solver.sparsity_in("a"), a_nz.tolist()),  # from a list: half the time of an array
            lba=np.concatenate(lo), uba=np.concatenate(hi), lbx=lbx, ubx=ubx,
        )
        if not self.solver.stats().get("success", False):
            return None
        return np.asarray(res["x"]).reshape(-1)


def planar_tube(p: TubeChord, frame) -> bool:
    """Whether the tube's binormal m2 is a flat (pinned) axis of the piece."""
    return bool(np.linalg.norm(frame[2][list(p.flat)]) > 1 - 1e-12)


def _region_rows(p: ArcPiece, n: int, origin):
    """An arc piece's rows: each control point in the regions of the spans it shapes, tightened
    by LIMIT_MARGIN of the band (coefficients, lower and upper bounds)."""
    g, lo, hi, ends = p.arc.rows(n)
    shift = np.einsum("ikx,x->ik", g, origin)
    room = np.where(ends, 0.0, LIMIT_MARGIN * p.arc.band)  # the arc's ends lie on its end rows
    return g.reshape(-1), (lo - shift + room).reshape(-1), (hi - shift - room).reshape(-1)


def feed_rows(p: TubeChord, n: int, frame, duration: float, shrink: float) -> tuple[np.ndarray, np.ndarray]:
    """The feed polygon's rows over consecutive point pairs, (rows (m, 6), offsets (m,)):
    row (j, f) is D1[j, j] dirs[j, f] . Q_j + D1[j, j+1] dirs[j, f] . Q_j+1 <= offset."""
    d1 = operators(n)[0]
    dirs = _feed_directions(p, n, frame)  # (n-1, nf, 3)
    pair = np.stack([np.diag(d1), np.diag(d1, 1)], axis=1)  # (n-1, 2)
    rows = np.einsum("jp,jfx->jfpx", pair, dirs).reshape(-1, 6)
    radius = p.feed * duration * math.sqrt(1.0 - FEED_OUT_OF_PLANE ** 2) * shrink
    offs = np.tile(np.concatenate([FACET_OFFSETS * radius, [FEED_OUT_OF_PLANE * p.feed * duration * shrink] * 2]),
                   n - 1)
    return rows, offs


def _feed_directions(p: TubeChord, n: int, frame) -> np.ndarray:
    """Per velocity control point, the feed polygon's facet normals (n-1, nf, 3): turned to the
    chord, or on an arc piece to the arc's tangent where that point acts."""
    d, m1, m2 = frame
    if isinstance(p, ArcPiece):
        (d, m1), m2 = p.arc.feed_frames(n), p.arc.normal  # (n-1, 3) each
    else:
        d, m1 = np.tile(d, (n - 1, 1)), np.tile(m1, (n - 1, 1))
    m2 = np.broadcast_to(m2, d.shape)
    turned = FACETS[None, :, :1] * d[:, None] + FACETS[None, :, 1:] * m1[:, None]
    return np.concatenate([turned, m2[:, None], -m2[:, None]], axis=1)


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


@lru_cache(maxsize=512)
def window_lp(ns: tuple[int, ...], feeds: tuple[bool, ...], regions: tuple[int, ...] | None = None,
              timed: bool = False) -> WindowLP:
    """The LP for a window shape, built once and reused."""
    return WindowLP(ns, feeds, regions or (0,) * len(ns), timed)


def region_counts(pieces: list[TubeChord], ns) -> tuple[int, ...]:
    """``window_lp``'s ``regions``: an arc piece's region rows per control point, else 0."""
    return tuple(p.arc.rows(n)[0].shape[1] if isinstance(p, ArcPiece) else 0 for p, n in zip(pieces, ns))


def release_lps() -> None:
    """Drop the cached window LPs (up to 512 of about 1 MB each) once a long plan is done, so
    that its table's check and writing have the memory."""
    window_lp.cache_clear()
