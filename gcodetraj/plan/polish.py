"""The polish: one NLP over a whole run's control points and durations, from its rolling-horizon plan.

The rolling horizon fixes the durations of each LP and searches them window by window, and
each window must be able to stop at its end; its plan is feasible but not a local optimum of
the run. Here every piece's spline is first refined for more freedom (each knot span cut in up
to REFINE, as the budget allows: the same curve exactly, so the plan stays feasible), then
IPOPT moves the points and the durations together, from that feasible start, under the same
constraints in a time-scaled form (docs/METHOD.md, section 3a):
- the tube and region rows, the rest at the run's end, the start at rest: linear in the points;
- the hull limits |D_r P| <= lim T^r as (D_r P) / (1 + s)^r within lim T0^r, with
  T = T0 (1 + s): one two-sided row each;
- the feed polygon likewise, with (1 + s);
- the joins: equal velocity and acceleration across each junction, bilinear in P and s.
All limits and tubes are tightened by MARGIN. The result is only a proposal: the caller
re-stitches it (each piece's first points from the previous piece's end state) and checks
every piece exactly, and keeps it only if it is faster.
"""

from __future__ import annotations

from functools import lru_cache

import casadi as ca
import numpy as np
import scipy.sparse as sp

from gcodetraj.limits import Limits
from gcodetraj.plan.pieces import TubeChord
from gcodetraj.plan.window import (
    ChordSpline,
    State,
    WindowRows,
    banded,
    feed_rows,
    operators,
    region_counts,
)
from gcodetraj.spline.bspline import basis_matrix, clamped_knots

# Spans per span of the rolling-horizon plan, at most. More freedom, more time: the OMG-tools
# pocket at 0.2 mm (6.000 s planned) polished with 1 / 2 / 3 / 4: 5.993 / 5.978 / 5.976 / 5.975 s.
REFINE = 3
# The refined points a run's polish may have per second of its reference time, and at most (the
# NLP is one piece of memory). IPOPT takes 0.7-1 ms per point (30-60 iterations) on the samples,
# so the polish costs at most about half the motion time it plans. Where it polishes, the rolling
# horizon only finds a start: pocket.ngc at 0.001 mm (302 points per second) compiles in 8.3 s
# polished (9.29 -> 8.43 s of motion), and in 10.7 s searched at 300.
POINTS_PER_S = 400.0
MOST_POINTS = 6000
# Relative tightening of the limits and the tubes: IPOPT's tolerances stay far inside it, and
# the re-stitching moves points by rounding only.
MARGIN = 2e-6
# The durations may shrink to this share of the plan's, or grow to 1 + that.
REACH = 0.8
# IPOPT starts from the plan slowed down by this share (the same curves, so still feasible, and
# off the hull limits it touches): fewer iterations spent leaving the boundary.
START_SLOWER = 0.01
# A small initial barrier and bound push keep IPOPT near its feasible start (as exact_nlp.py).
# MUMPS orders the run's banded KKT system by AMD: 30-40 % less CPU than its automatic choice
# (star at 0.2 mm 7.4 -> 4.4 s, pocket.ngc at 0.001 mm 6.2 -> 4.2 s), the same iterations.
_OPTS = {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes", "ipopt.max_iter": 200,
         "ipopt.tol": 1e-7, "ipopt.constr_viol_tol": 1e-9, "ipopt.mu_init": 1e-4,
         "ipopt.bound_push": 1e-8, "ipopt.bound_frac": 1e-8, "ipopt.warm_start_init_point": "yes",
         "ipopt.mumps_pivot_order": 0}


@lru_cache(maxsize=None)
def _refinement(n: int, factor: int) -> np.ndarray:
    """(m, n): the control points of the same cubic on factor times the spans, m = factor (n - 3) + 3."""
    m = factor * (n - 3) + 3
    u = np.linspace(0.0, 1.0, 8 * m)
    return np.linalg.lstsq(basis_matrix(clamped_knots(3, m), 3, u), basis_matrix(clamped_knots(3, n), 3, u),
                           rcond=None)[0]


def refine_factor(ns, reference_time: float) -> int:
    """The most spans per span (up to REFINE) a run planned with ``ns`` control points per piece
    may be polished with, within its budget; 0: not polished."""
    budget = min(MOST_POINTS, POINTS_PER_S * reference_time)
    return next((f for f in range(REFINE, 0, -1) if sum(f * (n - 3) + 3 for n in ns) <= budget), 0)


def refined(plan: ChordSpline, factor: int) -> ChordSpline:
    """The same motion on ``factor`` times the knot spans."""
    return ChordSpline(_refinement(len(plan.ctrl), factor) @ plan.ctrl, plan.duration)


def polished(pieces: list[TubeChord], plan: list[ChordSpline], start: np.ndarray, lim: Limits,
             frames: list, feeds: tuple[bool, ...]) -> list[ChordSpline] | None:
    """IPOPT's proposal for the run ``pieces`` (from rest at ``start`` to rest), from the
    feasible ``plan`` (whose pieces may have any control-point counts), or None where IPOPT
    failed; ``feeds``: which pieces get feed rows. The proposal still has to be stitched and
    checked (coupled._polish)."""
    ns = tuple(len(s.ctrl) for s in plan)
    rows = WindowRows(ns, feeds, region_counts(pieces, ns))
    t0 = np.array([s.duration for s in plan])
    x0 = np.concatenate([s.ctrl[:-1] for s in plan[:-1]] + [plan[-1].ctrl]) - start
    x = ca.MX.sym("x", rows.n_points)  # MX: the sparse products stay one node each (SX took 1-3 s to build)
    s = ca.MX.sym("s", rows.w)
    g, lbg, ubg = _constraints(rows, pieces, t0, start, lim, frames, x, s)
    lbx, ubx = rows.variable_bounds(pieces, t0, State(start, np.zeros(3), np.zeros(3)), [False] * rows.w)
    solver = ca.nlpsol("polish", "ipopt", {"x": ca.vertcat(x, s), "f": ca.dot(ca.DM(t0 / t0.sum()), 1 + s), "g": g},
                       _OPTS)
    res = solver(x0=np.concatenate([x0.reshape(-1), np.full(rows.w, START_SLOWER)]), lbg=lbg, ubg=ubg,
                 lbx=np.concatenate([lbx, np.full(rows.w, -REACH)]), ubx=np.concatenate([ubx, np.full(rows.w, REACH)]))
    # At the iteration limit the iterate is still a proposal: the checks decide (systems.ngc at
    # 0.2 mm: 200 iterations of 0.6 s, 26.36 -> 10.63 s, else thrown away for the full search)
    if solver.stats()["return_status"] not in ("Solve_Succeeded", "Solved_To_Acceptable_Level",
                                               "Maximum_Iterations_Exceeded"):
        return None
    out = np.asarray(res["x"]).reshape(-1)
    pts = out[:rows.n_points].reshape(-1, 3) + start
    durations = t0 * (1.0 + out[rows.n_points:])
    return [ChordSpline(pts[rows.first[k]: rows.first[k] + n].copy(), float(durations[k])) for k, n in enumerate(ns)]


def _constraints(rows: WindowRows, pieces, t0, start, lim: Limits, frames, x, s):
    """(g, lbg, ubg): the linear rows, then the hull and feed rows by power r of (1 + s), then
    the joins; each group one sparse product, so the expression graph stays small."""
    shrink = 1.0 - MARGIN
    linear, lin_lo, lin_hi = [], [], []
    scaled = {1: [], 2: [], 3: []}  # r -> (row matrix, its piece, lower bound): (A x) / (1 + s_k)^r <= 1
    for k, (p, n) in enumerate(zip(pieces, rows.ns)):
        vals, cols, lo, hi = rows.shape_rows(pieces, k, start, frames[k], lean=True)  # a quarter less IPOPT time
        linear.append(_matrix(vals, cols, rows.n_points))
        lin_lo.append(lo)
        lin_hi.append(hi)
        idx = rows.points(k)
        moving = ~np.asarray(p.flat)  # a flat axis is fixed: its rows are 0
        for r, (op, limit) in enumerate(zip(banded(n), lim), 1):
            per_axis = (op[None] / (limit * t0[k] ** r)[:, None, None])[moving].reshape(-1, r + 1)
            cols = rows.block_columns(f"lim{r}", k, idx).reshape(3, n - r, r + 1)[moving].reshape(-1, r + 1)
            scaled[r].append((_matrix(per_axis / shrink, cols, rows.n_points), k, -1.0))
        if rows.feeds[k]:
            frows, offs = feed_rows(p, n, frames[k], t0[k], shrink)
            feed = _matrix(frows / offs[:, None], rows.block_columns("feed", k, idx), rows.n_points)
            scaled[1].append((feed, k, -np.inf))
    d1, d2, _ = operators(rows.ns[-1])
    last = rows.points(rows.w - 1)
    rest = np.concatenate([np.stack([d1[-1]] * 3), np.stack([d2[-1]] * 3)])  # the run ends at rest
    linear.append(_matrix(rest, np.concatenate([last.T, last.T]), rows.n_points))
    lin_lo.append(np.zeros(6))
    lin_hi.append(np.zeros(6))
    g, lbg, ubg = [_product(linear, x)], lin_lo, lin_hi
    slow = 1.0 / (1.0 + s)
    for r, blocks in scaled.items():
        owner = np.concatenate([np.full(a.shape[0], k) for a, k, _ in blocks])
        g.append(_product([a for a, _, _ in blocks], x) * _pick(owner, rows.w, slow ** r))
        lbg.append(np.concatenate([np.full(a.shape[0], low) for a, _, low in blocks]))
        ubg.append(np.ones(len(owner)))
    g.append(_joins(rows, t0, x, s))
    lbg.append(np.zeros(6 * (rows.w - 1)))
    ubg.append(np.zeros(6 * (rows.w - 1)))
    return ca.vertcat(*g), np.concatenate(lbg), np.concatenate(ubg)


def _joins(rows: WindowRows, t0, x, s):
    """Equal velocity and acceleration across each junction (scaled by the shorter piece's
    duration, as the LP's join rows): v_k (1 + s_k+1) = v_k+1 (1 + s_k), a_k (1 + s_k+1)^2 =
    a_k+1 (1 + s_k)^2, with v and a those at the plan's durations, per axis."""
    ends = {1: ([], []), 2: ([], [])}  # order -> (rows at piece k's end, rows at piece k+1's start)
    for k in range(rows.w - 1):
        here, there = rows.points(k), rows.points(k + 1)
        tau = min(t0[k], t0[k + 1])
        for r in (1, 2):
            left = operators(rows.ns[k])[r - 1][-1] * (tau / t0[k]) ** r
            right = operators(rows.ns[k + 1])[r - 1][0] * (tau / t0[k + 1]) ** r
            ends[r][0].append(_matrix(np.tile(left, (3, 1)), here.T, rows.n_points))
            ends[r][1].append(_matrix(np.tile(right, (3, 1)), there.T, rows.n_points))
    prev = np.repeat(np.arange(rows.w - 1), 3)
    nxt = prev + 1
    out = []
    for r, (left, right) in ends.items():
        out.append(_product(left, x) * _pick(nxt, rows.w, (1 + s) ** r)
                   - _product(right, x) * _pick(prev, rows.w, (1 + s) ** r))
    return ca.vertcat(*out)


def _product(blocks: list[sp.spmatrix], x):
    """The stacked row blocks times x."""
    return ca.mtimes(ca.DM(sp.vstack(blocks).tocsc()), x)


def _pick(owner: np.ndarray, width: int, values):
    """values[owner], as one sparse product."""
    sel = sp.csr_matrix((np.ones(len(owner)), owner, np.arange(len(owner) + 1)), shape=(len(owner), width))
    return ca.mtimes(ca.DM(sel.tocsc()), values)


def _matrix(vals: np.ndarray, cols: np.ndarray, width: int) -> sp.csr_matrix:
    """A sparse row per row of ``cols`` (the variables it touches), with ``vals`` in the same shape."""
    m, per = cols.shape
    return sp.csr_matrix((np.asarray(vals, float).reshape(-1), cols.reshape(-1), np.arange(m + 1) * per),
                         shape=(m, width))
