"""Exact-path planner (``compile --mode exact``): thesis chapter 4, made rigorous.

The programmed path is kept unchanged. It is cut into smooth pieces (exact_path.py); on each
piece the time-optimal problem in the parameter domain is solved with hull-guaranteed limits
(exact_nlp.py, METHOD.md errata 4, 6, 7) and turned into a time trajectory evaluated exactly
(exact_time.py). The hull bounds are taken on m sub-intervals of every span of alpha (the
Bezier points of alpha, beta, gamma there and the path-derivative bounds there), which keeps
the maxima of the path and of the states from meeting at different places of a wide span;
with N = 150 the motion is within 7 % of the grid method's while the grid method breaks the
limits. Velocity and feed use the path's speed where alpha is (linear bounds of s~'^2 times
alpha on its Bezier points, _Problem._square_bounds); against the phase-plane v+a bound
(phase_plane.py, bench/bench_exact.py) the star and butterfly at their feeds are within 1.06.
After every solve the rigorous bounds are re-evaluated in numpy and, if
the solver left any ratio above 1, alpha is scaled down (v ~ sqrt(lambda), a ~ lambda,
j ~ lambda^1.5), so the guarantee never rests on the solver's tolerance. If IPOPT fails the
(scaled) initial guess is used: every positive alpha can be scaled into the limits, so a
piece never fails. Pieces whose problems are equal up to rounding (a pocket's corners and
sides) are solved once per program (shape_key). ``method="grid"`` is the STOTG baseline
(limits only at the knots), kept for comparison; its tables are expected to break limits
between grid points.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from gcodetraj.config import EXACT_SPANS_RANGE, MachineConfig
from gcodetraj.errors import ConfigError, GcodetrajError, InfeasibleError, SourceSpot
from gcodetraj.geometry.arc import Arc
from gcodetraj.geometry.base import Program
from gcodetraj.geometry.spline import Spline
from gcodetraj.numerics import CHECK_SLACK
from gcodetraj.plan.base import PlanResult, PlanStats, Progress, leading_dwells
from gcodetraj.plan.exact_nlp import (
    X_MIN,
    grid_bounds,
    grid_points,
    grid_solver,
    hull_solver,
    sub_operators,
)
from gcodetraj.plan.exact_path import Chain, Ease, SmoothPath, smooth_chains
from gcodetraj.plan.exact_time import PathPiece
from gcodetraj.plan.scurve import straight_chain_pieces
from gcodetraj.trajectory import Trajectory, TrajectoryPiece


@dataclass
class ExactStats(PlanStats):
    """PlanStats plus the solver's own share: ``nlp_solves`` (IPOPT), ``solve_s`` (its wall
    time), ``iterations``, and ``reused``, the pieces that took the solution of an equal
    earlier piece (no solve). Each piece is a smooth chain between two rests."""

    nlp_solves: int = 0
    solve_s: float = 0.0
    iterations: int = 0
    reused: int = 0


MIN_SPANS, MAX_SPANS = EXACT_SPANS_RANGE
EASE_SPANS = 2.0  # least width of each end ramp of g, in spans (see ramp_width)
RAMP_STARTS = 2.0  # end ramps of line and arc pieces, in full-start distances (see plan_chain)
SUB_TOTAL = 160  # about this many constraint sub-intervals per piece (m per span, SUB_MIN..SUB_MAX)
SUB_MIN, SUB_MAX = 1, 8
SUB_PLAIN = 4  # sub-intervals per span on pieces of lines and arcs only
CURVE_SPANS = 1.5  # spans of a curved piece per span of a line's rule (see default_spans)
FEED_SPANS = 16  # least spans of a piece held at its feed (see default_spans)
SPEED_BINDS = 0.4  # share of sub-intervals where v or F caps alpha first: speed rows (see _Problem)
SAFETY = 1.0 - CHECK_SLACK  # the guarantee keeps this much below the limits


def sub_per_span(n: int) -> int:
    """Sub-intervals m per span: finer constraints for few spans, the solve's size kept near
    SUB_TOTAL (its cost grows with N m, its conservatism falls with it)."""
    return int(np.clip(round(SUB_TOTAL / n), SUB_MIN, SUB_MAX))


def start_distance(v: float, a: float, j: float) -> float:
    """Distance of a full jerk-limited start from rest to v."""
    return v * (v / a + a / j) / 2.0 if v * j >= a * a else v * math.sqrt(v / j)


def feed_held(chain: Chain, length: float, v: float, a: float, j: float) -> bool:
    """Whether a piece of lines and arcs runs at its feed F between its end ramps: F below v and
    below every arc's curvature caps sqrt(a r) and (j r^2)^(1/3), and the piece long enough
    for two full starts to F."""
    feed = min(s.seg.feed for s in chain.subs)
    cap = v
    for s in chain.subs:
        if isinstance(s.seg, Arc):
            r = min(s.seg.r0, s.seg.r0 + s.seg.dr)
            cap = min(cap, math.sqrt(a * r), (j * r * r) ** (1.0 / 3.0))
    return feed < cap and length >= 2.0 * RAMP_STARTS * start_distance(feed, a, j)


def default_spans(path: SmoothPath, v: float, a: float, held: bool = False, curved: bool = False) -> int:
    """More spans for longer pieces (per v^2/a, the distance of a full speed change) and for
    more turning (one per 15 degrees); at least 32, which keeps a straight line within a few
    per cent of the analytic jerk-limited time. A piece ``held`` at its feed (feed_held) has
    alpha flat but near the ends: no spans for length, at least FEED_SPANS (lines at the feed
    1.0-1.3 % slower than with 32, arcspiral.ngc's arcs 1.2 %, for half the solve time).
    Turning still counts: the feed bound of a sub-interval loosens with the angle it spans.
    A ``curved`` piece (a spline in it) gets CURVE_SPANS times as many, at most 192: its speed
    changes along the whole piece (star 1.067 -> 1.054 of the v+a bound, butterfly 1.044 ->
    1.031, bench/bench_exact.py)."""
    n = 8 + (0.0 if held else path.length / (v * v / a)) + path.turning() / (math.pi / 12)
    least = FEED_SPANS if held else 32
    if curved:
        n *= CURVE_SPANS
    top = 192 if curved else 128
    return int(np.clip(16 * math.ceil(n / 16), least, top))  # multiples of 16: few solvers to build


class _Problem:
    """One piece's numbers: sub-interval bounds, normalisation, initial guess, rigorous check.

    Every span of alpha is cut into ``m`` equal sub-intervals; on each, the rigorous bounds P
    of |s~'|, |s~''|, |s~'''| per axis (exact_path.py) and the Bezier points of alpha, beta,
    gamma there (exact_nlp.sub_operators) give the hull bounds of METHOD.md erratum 6. Narrow
    intervals keep the maxima of the path and of the states from being taken at different
    places of a wide span.
    """

    def __init__(self, path: SmoothPath, n: int, limits, m: int | None = None):
        m = sub_per_span(n) if m is None else m
        self.path, self.n, self.m = path, n, m
        self.v, self.a, self.j = limits
        h = 1.0 / (n * m)
        edges = np.arange(n * m + 1) * h
        self.P = path.bounds(edges[:-1], edges[1:])  # (S, 3 orders, 3 axes)
        self.feed = path.feeds(edges[:-1], edges[1:])
        # the axes that move; one with bounds at rounding level only (a plane's normal) is left
        # to certify, which checks every axis
        size = self.P.max(axis=(0, 2), keepdims=True)
        self.axes = np.nonzero(np.any(self.P > 1e-9 * size, axis=(0, 1)))[0]
        self.ea, self.eb, self.eg = sub_operators(n, m)
        # alpha_ref: the speed limit on the fastest sub-interval sets the scale of x = alpha / alpha_ref
        top = np.max(self.P[:, 0, :] / self.v)
        self.alpha_ref = 1.0 / top**2 if top > 0 else 1.0
        self.a_upper = self._a_upper()
        self.sq = self._square_bounds(edges)
        # speed rows in the NLP only on curves where velocity or feed caps alpha before the
        # acceleration and jerk terms do on SPEED_BINDS of the sub-intervals or more (star F50
        # 71 %, butterfly F40 89 %, corpus NURBS 88-94 %; tut.ngc's short fast splines 34 % and
        # the star at F100 17 % gain nothing from them). On lines and arcs |s~'| is flat but in
        # the end ramps (the rows cost the pocket 2.5x the CPU for 0.1 %). certify uses them always.
        curved = any(isinstance(sub.seg, Spline) for sub in path.subs)
        self.speed_rows = curved and float(np.mean(self.a_upper < self._motion_cap())) >= SPEED_BINDS
        # an axis is never faster than the path: with the feed below every v the feed rows
        # imply the velocity rows, which are left out (A keeps the velocity cap instead)
        self.axis_rows = self.speed_rows and not bool(np.all(self.feed < self.v.min()))

    def _v_upper(self) -> np.ndarray:
        """Velocity as an upper bound on alpha over each sub-interval (physical units)."""
        with np.errstate(divide="ignore"):
            return np.min((self.v / self.P[:, 0, :]) ** 2, axis=1)

    def _a_upper(self) -> np.ndarray:
        """Velocity and feed as upper bounds on alpha over each sub-interval (physical units)."""
        with np.errstate(divide="ignore"):
            speed = np.linalg.norm(self.P[:, 0, :], axis=1)
            return np.minimum(self._v_upper(), np.where(np.isfinite(self.feed), (self.feed / speed) ** 2, np.inf))

    def _square_bounds(self, edges: np.ndarray) -> np.ndarray:
        """Linear upper bounds l0 (1 - t) + l1 t of f = s~_i'^2 (each axis) and |s~'|^2 (feed)
        on each sub-interval, (S, 2 ends, 3 axes + feed): the chord through the end values plus
        h^2/8 max |f''| (f'' = 2 (s~''^2 + s~' s~'''), bounded by P), or the constant P1^2 where
        that is lower on average. Multiplied with alpha on its Bezier points (square_products)
        they bound v^2 and the speed^2 where alpha is, not at the path's maximum."""
        h, P1, P2, P3 = edges[1] - edges[0], self.P[:, 0], self.P[:, 1], self.P[:, 2]
        sq = self.path.derivatives(edges)[1] ** 2
        sq = np.hstack([sq, sq.sum(axis=1, keepdims=True)])
        n1, n2, n3 = (np.linalg.norm(x, axis=1, keepdims=True) for x in (P1, P2, P3))
        err = 0.25 * h * h * np.hstack([P2 * P2 + P1 * P3, n2 * n2 + n1 * n3])
        chord = np.stack([sq[:-1] + err, sq[1:] + err], axis=1)
        flat = np.hstack([P1 * P1, n1 * n1])[:, None, :]
        use = chord.sum(axis=1, keepdims=True) < 2.0 * flat
        out = np.where(use, chord, flat) * (1 + 1e-12)
        return np.maximum(out, 1e-12 * out.max())  # rounding noise near rest: equal pieces, equal keys

    def square_products(self, alpha: np.ndarray) -> np.ndarray:
        """Upper bounds of s~_i'^2 alpha (3 axes) and |s~'|^2 alpha (feed) on each sub-interval,
        (S, 4): the largest Bezier point of the degree-4 product of the linear bound and alpha."""
        a = np.maximum((self.ea @ alpha).reshape(-1, 4, 1), 0.0)
        l0, l1 = self.sq[:, 0], self.sq[:, 1]
        c = [l0 * a[:, 0], (3.0 * l0 * a[:, 1] + l1 * a[:, 0]) / 4.0, (l0 * a[:, 2] + l1 * a[:, 1]) / 2.0,
             (l0 * a[:, 3] + 3.0 * l1 * a[:, 2]) / 4.0, l1 * a[:, 3]]
        return np.max(np.stack(c), axis=0)

    def hull_params(self) -> np.ndarray:
        """(part, axis, sub-interval) for the 7 per-axis parts, then the feed's (end, sub-interval)."""
        r, P, ax, n = self.alpha_ref, self.P, self.axes, self.n
        q = r**1.5 / self.j[ax]
        v2 = self.v[ax] ** 2
        parts = [P[:, 1, ax] * r / self.a[ax], P[:, 0, ax] * r / self.a[ax] * n,
                 P[:, 2, ax] * q, 3.0 * P[:, 1, ax] * q * n, P[:, 0, ax] * q * n * n,
                 self.sq[:, 0, ax] * r / v2, self.sq[:, 1, ax] * r / v2]
        with np.errstate(divide="ignore"):
            f2 = np.where(np.isfinite(self.feed), r / self.feed**2, 0.0)
        return np.concatenate([c.T.ravel() for c in parts] + [self.sq[:, 0, 3] * f2, self.sq[:, 1, 3] * f2])

    def state_bounds(self, alpha: np.ndarray):
        """Per sub-interval: max alpha, max |beta|, max |gamma| over its Bezier points."""
        A = np.maximum((self.ea @ alpha).reshape(-1, 4).max(axis=1), 0.0)
        B = np.abs(self.eb @ alpha).reshape(-1, 3).max(axis=1)
        G = np.abs(self.eg @ alpha).reshape(-1, 2).max(axis=1)
        return A, B, G

    def _motion_cap(self) -> np.ndarray:
        """Per sub-interval, alpha under the alpha terms alone of the acceleration and jerk
        bounds (P2 A <= a, P3 A^1.5 <= j): above what those limits allow."""
        with np.errstate(divide="ignore"):
            return np.minimum(np.min(self.a / self.P[:, 1], axis=1), np.min((self.j / self.P[:, 2]) ** (2 / 3), axis=1))

    def guess(self) -> np.ndarray:
        """Alpha points under every local cap they act on, in units of alpha_ref: speed and
        feed, and the alpha terms alone of the acceleration and jerk bounds (P2 A <= a,
        P3 A^1.5 <= j); certify then scales for the beta and gamma terms."""
        ub = np.full(self.n + 3, np.inf)
        per_span = np.minimum(self.a_upper, self._motion_cap()).reshape(self.n, self.m).min(axis=1) / self.alpha_ref
        for k in range(self.n):
            ub[k:k + 4] = np.minimum(ub[k:k + 4], per_span[k])
        return np.maximum(np.minimum(ub, 1.0), X_MIN)

    def motion_bounds(self, alpha: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Rigorous upper bounds of |v|, |a|, |j| per sub-interval and axis, each (S, 3), for
        alpha (physical units): METHOD.md erratum 6 on each sub-interval."""
        A, B, G = (x[:, None] for x in self.state_bounds(alpha))
        P1, P2, P3 = self.P[:, 0], self.P[:, 1], self.P[:, 2]
        v = np.sqrt(self.square_products(alpha)[:, :3])
        return v, P2 * A + P1 * B, np.sqrt(A) * (P3 * A + 3.0 * P2 * B + P1 * G)

    def ratios(self, alpha: np.ndarray) -> tuple[float, float, float, float]:
        """Worst rigorous v, a, j, feed ratios of alpha (physical units) over every sub-interval."""
        bv, ba, bj = self.motion_bounds(alpha)
        with np.errstate(invalid="ignore", divide="ignore"):
            rf = np.nanmax(np.sqrt(self.square_products(alpha)[:, 3]) / self.feed)
        return float(np.max(bv / self.v)), float(np.max(ba / self.a)), float(np.max(bj / self.j)), float(rf)

    def certify(self, alpha: np.ndarray) -> np.ndarray:
        rv, ra, rj, rf = self.ratios(alpha)
        worst = [1.0]
        if max(rv, rf) > 0:
            worst.append(1.0 / max(rv, rf) ** 2)
        if ra > 0:
            worst.append(1.0 / ra)
        if rj > 0:
            worst.append(rj ** (-2.0 / 3.0))
        return alpha * min(worst) * SAFETY


def _rounded(x: np.ndarray) -> np.ndarray:
    """x to about 10 significant digits: pieces equal up to rounding get equal keys."""
    mant, ex = np.frexp(x)
    return np.ldexp(np.round(mant, 10), ex)


def shape_key(prob: _Problem, p: np.ndarray) -> tuple:
    """The hull NLP's data up to rounding and the order of the axes (the NLP is symmetric in
    them). Equal keys mean the same problem, so a cached x is that problem's solution."""
    na, S = max(len(prob.axes), 1), prob.n * prob.m
    p = _rounded(p)
    blocks = p[:7 * na * S].reshape(7, na, S)
    axes = sorted(blocks[:, a].tobytes() for a in range(na))
    return (prob.n, prob.m, prob.speed_rows, prob.axis_rows, *axes, p[7 * na * S:].tobytes())


def _solve_hull(prob: _Problem, stats: PlanStats, solved: dict | None = None) -> np.ndarray:
    """The certified alpha of prob. ``solved`` maps shape_key to (x, failure) of earlier solves:
    a repeated piece (a pocket's equal corners and sides) reuses x and is certified on its own."""
    p = prob.hull_params() if len(prob.axes) else np.zeros(9 * prob.n * prob.m)
    key = shape_key(prob, p) if solved is not None else None
    if key is not None and key in solved:
        x, failure = solved[key]
        stats.reused += 1
    else:
        x, failure = _ipopt_hull(prob, p, stats)
        if key is not None:
            solved[key] = (x, failure)
    if failure:
        stats.fallbacks.append({"line": prob.path.subs[0].seg.line, "reason": failure})
    return prob.certify(np.maximum(x, X_MIN) * prob.alpha_ref)


def _ipopt_hull(prob: _Problem, p: np.ndarray, stats: PlanStats) -> tuple[np.ndarray, str]:
    """(x, failure): the hull NLP's alpha / alpha_ref, or the scaled guess and why."""
    n, S = prob.n, prob.n * prob.m
    solver, _, _ = hull_solver(n, prob.m, max(len(prob.axes), 1), prob.speed_rows, prob.axis_rows)
    x0 = prob.certify(prob.guess() * prob.alpha_ref) / prob.alpha_ref  # a feasible start
    x0 = np.maximum(x0, X_MIN)
    A0, B0, G0 = prob.state_bounds(x0)
    A0, B0, G0 = np.maximum(A0, X_MIN), B0 / n, G0 / n**2  # the NLP's units (exact_nlp.hull_solver)
    lbx = np.concatenate([np.full(n + 3 + S, X_MIN), np.zeros(2 * S)])
    a_top = np.inf if prob.axis_rows else (prob._v_upper() if prob.speed_rows else prob.a_upper) / prob.alpha_ref
    a_top = np.broadcast_to(a_top, (S,))
    ubx = np.concatenate([np.full(n + 3, np.inf), a_top, np.full(2 * S, np.inf)])
    t0 = time.perf_counter()
    sol = solver(x0=np.concatenate([x0, A0, B0, G0]), p=p, lbx=lbx, ubx=ubx, lbg=-np.inf, ubg=0.0)
    stats.solve_s += time.perf_counter() - t0
    stats.nlp_solves += 1
    stats.iterations += int(solver.stats().get("iter_count", 0))
    _raise_if_interrupted(solver)
    x = np.asarray(sol["x"]).ravel()[:n + 3]
    if solver.stats().get("success", False) and np.all(np.isfinite(x)) and np.all(x > 0):
        return x, ""
    return x0, f"IPOPT: {solver.stats().get('return_status')}; used the scaled guess"


def _raise_if_interrupted(solver) -> None:
    """CasADi turns a KeyboardInterrupt (SIGINT, SIGTERM: cli/common.py) inside IPOPT into a
    failed solve ("NonIpopt_Exception_Thrown", its only source here: our NLPs are CasADi
    expressions without Python callbacks); passed on, so the command stops instead of planning
    the next chain with the solve's fallback."""
    if solver.stats().get("return_status") == "NonIpopt_Exception_Thrown":
        raise KeyboardInterrupt


def _grid_params(prob: _Problem) -> np.ndarray:
    n, r = prob.n, prob.alpha_ref
    wk = grid_points(n)
    _, s1, s2, s3 = prob.path.derivatives(wk)
    feed = prob.path.feeds(wk, wk)
    pf = np.where(np.isfinite(feed), np.sum(s1**2, axis=1) * r / np.where(np.isfinite(feed), feed, 1.0) ** 2, 0.0)
    q = r**1.5 / prob.j
    rows = np.hstack([s1**2 * r / prob.v**2, pf[:, None], s2 * r / prob.a, s1 * r / prob.a,
                      s3 * q, 3.0 * s2 * q, s1 * q])
    return rows.ravel()


def _solve_grid(prob: _Problem, stats: PlanStats) -> np.ndarray:
    n = prob.n
    solver, _, _ = grid_solver(n)
    lbg, ubg = grid_bounds(n)
    x0 = prob.guess() * 1e-2
    lbx, ubx = np.full(n + 3, X_MIN), np.full(n + 3, np.inf)
    t0 = time.perf_counter()
    sol = solver(x0=x0, p=_grid_params(prob), lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
    stats.solve_s += time.perf_counter() - t0
    stats.nlp_solves += 1
    x = np.asarray(sol["x"]).ravel()
    stats.iterations += int(solver.stats().get("iter_count", 0))
    _raise_if_interrupted(solver)
    if not (solver.stats().get("success", False) and np.all(np.isfinite(x)) and np.all(x > 0)):
        stats.fallbacks.append({"line": prob.path.subs[0].seg.line,
                                "reason": f"IPOPT (grid): {solver.stats().get('return_status')}"})
        return prob.certify(prob.guess() * prob.alpha_ref)
    return np.maximum(x, X_MIN) * prob.alpha_ref  # not certified: that is the point of the baseline


def plan_exact(program: Program, config: MachineConfig, progress: Progress | None = None, *,
               method: str = "hull", n_spans: int | None = None, stop_every_block: bool = False) -> PlanResult:
    """Plan the programmed path exactly; every piece starts and ends at rest.

    ``progress(done_chains, total_chains)``, if given, is called after each smooth chain.
    ``method``: "hull" (guaranteed limits, the product) or "grid" (the STOTG baseline).
    ``n_spans``: knot spans N of alpha per smooth piece (default: ``config.planner.exact_spans``,
    else from length and turning). ``stop_every_block``: every programmed block is its own
    rest-to-rest piece (the exact-stop baseline, ``compile --mode stop``).
    """
    if method not in ("hull", "grid"):
        raise ConfigError(f"exact method must be 'hull' or 'grid', got {method!r}")
    if n_spans is not None and not (MIN_SPANS <= int(n_spans) <= MAX_SPANS):
        raise ConfigError(f"n_spans = {n_spans} is out of range: expected {MIN_SPANS} <= N <= {MAX_SPANS}")
    if n_spans is None:
        n_spans = config.planner.exact_spans
    t_start = time.perf_counter()
    chains = smooth_chains(program, stop_every_block)
    if not chains:
        raise GcodetrajError("the program has no motion to plan", SourceSpot(program.file))
    limits = config.limits.to_limits()
    stats = ExactStats(pieces=len(chains))
    first = chains[0].subs[0]
    out = leading_dwells(program, first.seg.at(np.array([first.u0]))[0])
    solved: dict = {}  # shape_key -> (x, failure), for this program only
    for done, chain in enumerate(chains, 1):
        out.extend(plan_chain(chain, limits, method, n_spans, stats, program.file, solved))
        if progress is not None:
            progress(done, len(chains))
    stats.wall_s = time.perf_counter() - t_start
    return PlanResult(Trajectory(out), stats)


def ramp_width(length: float, n: int, v: float, a: float, j: float, starts: float = 1.0) -> float:
    """Width e of each end ramp of g (in w): ``starts`` distances of a full jerk-limited start
    (rest to v), at least EASE_SPANS spans, at most half the piece."""
    d = start_distance(v, a, j)
    return float(np.clip(starts * d / length if length > 0 else 0.5, EASE_SPANS / n, 0.5))


def plan_chain(chain: Chain, limits, method, n_spans, stats, file, solved: dict) -> list:
    """One smooth chain from rest to rest: its PathPiece, or the closed-form S-curve of a
    straight chain (scurve.py), and the dwell after it."""
    v, a, j = limits
    pieces = straight_chain_pieces(chain, limits) if method == "hull" else None
    if pieces is not None:
        return pieces + _dwell_after(chain)
    probe = SmoothPath(chain, Ease(0.25))
    curved = any(isinstance(s.seg, Spline) for s in chain.subs)
    held = not curved and feed_held(chain, probe.length, float(v.min()), float(a.min()), float(j.min()))
    n = int(n_spans) if n_spans is not None else default_spans(probe, float(v.min()), float(a.min()), held, curved)
    # Lines and arcs: ramps of RAMP_STARTS start distances (to the feed where it is below v)
    # leave alpha room to shape the start (lines where v is reached 1.3 % above the analytic
    # time, not 4-7 %; pocket 1.1 % faster). On splines, where curvature mostly sets the
    # speed, wider ramps lose (star +1 %): one start distance to v.
    speed = float(v.min()) if curved else min(float(v.min()), min(s.seg.feed for s in chain.subs))
    e = ramp_width(probe.length, n, speed, float(a.min()), float(j.min()), 1.0 if curved else RAMP_STARTS)
    path = SmoothPath(chain, Ease(e))
    # Lines and arcs need fewer constraint intervals than splines: SUB_PLAIN = 4 keeps straight
    # lines within 8 % of the analytic optimum (m = 2: 9.6 %, m = 5: 7.6 %).
    prob = _Problem(path, n, limits, None if curved else SUB_PLAIN)
    if not np.all(np.isfinite(prob.P)):
        line = chain.subs[0].seg.line
        raise InfeasibleError(f"the path derivatives are unbounded at line {line}", SourceSpot(file, line))
    alpha = _solve_hull(prob, stats, solved) if method == "hull" else _solve_grid(prob, stats)
    return [PathPiece(path, alpha)] + _dwell_after(chain)


def _dwell_after(chain: Chain) -> list:
    if chain.dwell_after <= 0:
        return []
    return [TrajectoryPiece.dwell(chain.subs[-1].seg.at(np.array([chain.subs[-1].u1]))[0],
                                  chain.dwell_after, chain.stop_line)]
