"""Exact-path planner (``compile --mode exact``): thesis chapter 4, made rigorous.

The programmed path is kept unchanged. It is cut into smooth pieces (exact_path.py); on each
piece the time-optimal problem in the parameter domain is solved with hull-guaranteed limits
(exact_nlp.py, METHOD.md errata 4, 6, 7) and turned into a time trajectory evaluated exactly
(exact_time.py). After every solve the rigorous span bounds are re-evaluated in numpy and, if
the solver left any ratio above 1, alpha is scaled down (v ~ sqrt(lambda), a ~ lambda,
j ~ lambda^1.5), so the guarantee never rests on the solver's tolerance. If IPOPT fails the
(scaled) initial guess is used: every positive alpha can be scaled into the limits, so a
piece never fails. ``method="grid"`` is the STOTG baseline (limits only at the knots), kept
for comparison; its tables are expected to break limits between grid points.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from gcodetraj.config import MachineConfig
from gcodetraj.errors import ConfigError, GcodetrajError, InfeasibleError, SourceSpot
from gcodetraj.geometry.base import Program
from gcodetraj.plan.coupled import PlanResult, PlanStats
from gcodetraj.plan.exact_nlp import X_MIN, grid_bounds, grid_solver, hull_solver, operators
from gcodetraj.plan.exact_path import Chain, Ease, SmoothPath, smooth_chains
from gcodetraj.plan.exact_time import PathPiece
from gcodetraj.trajectory import Trajectory, TrajectoryPiece

@dataclass
class ExactStats(PlanStats):
    """PlanStats plus the solver's own share: ``solve_s`` (IPOPT wall time), ``iterations``."""

    solve_s: float = 0.0
    iterations: int = 0


MIN_SPANS, MAX_SPANS = 4, 400
EASE_SPANS = 2.0  # width of each end ramp of g, in spans
SAFETY = 1.0 - 1e-9  # the guarantee keeps this much below the limits


def default_spans(path: SmoothPath, v: float, a: float) -> int:
    """More spans for longer pieces (per v^2/a, the distance of a full speed change) and for
    more turning (one per 15 degrees)."""
    scale = v * v / a
    n = 8 + path.length / scale + path.turning() / (math.pi / 12)
    return int(np.clip(math.ceil(n), 10, 120))


class _Problem:
    """One piece's numbers: span bounds, normalisation, initial guess, rigorous check."""

    def __init__(self, path: SmoothPath, n: int, limits):
        self.path, self.n = path, n
        self.v, self.a, self.j = limits
        h = 1.0 / n
        self.P = np.stack([path.bounds(k * h, (k + 1) * h) for k in range(n)])  # (N, 3 orders, 3 axes)
        self.feed = np.array([path.feed_of_range(k * h, (k + 1) * h) for k in range(n)])
        # alpha_ref: the speed limit on the fastest span sets the scale of x = alpha / alpha_ref
        top = np.max(self.P[:, 0, :] / self.v)
        self.alpha_ref = 1.0 / top**2 if top > 0 else 1.0
        self.ub = self._x_upper()

    def _x_upper(self) -> np.ndarray:
        """Velocity and feed as upper bounds on each alpha point (max over its spans)."""
        with np.errstate(divide="ignore"):
            per_span = np.min((self.v / self.P[:, 0, :]) ** 2, axis=1)
            speed = np.linalg.norm(self.P[:, 0, :], axis=1)
            per_span = np.minimum(per_span, np.where(np.isfinite(self.feed), (self.feed / speed) ** 2, np.inf))
        ub = np.full(self.n + 3, np.inf)
        for k in range(self.n):
            ub[k:k + 4] = np.minimum(ub[k:k + 4], per_span[k])
        return ub / self.alpha_ref

    def hull_params(self) -> np.ndarray:
        r, P = self.alpha_ref, self.P
        pa2, pa1 = P[:, 1] * r / self.a, P[:, 0] * r / self.a
        q = r**1.5 / self.j
        return np.hstack([pa2, pa1, P[:, 2] * q, 3.0 * P[:, 1] * q, P[:, 0] * q]).ravel()

    def guess(self) -> np.ndarray:
        x = np.minimum(self.ub, 1.0)
        x[1:-1] = np.maximum(x[1:-1], X_MIN)
        x[0] = x[-1] = 0.0
        return x

    def ratios(self, alpha: np.ndarray) -> tuple[float, float, float, float]:
        """Worst rigorous v, a, j, feed ratios of alpha (physical units) over every span."""
        _, db, dg = operators(self.n)
        cb, cg = np.abs(db @ alpha), np.abs(dg @ alpha)
        k = np.arange(self.n)
        A = np.max(np.stack([alpha[k + i] for i in range(4)]), axis=0)[:, None]
        B = np.max(np.stack([cb[k + i] for i in range(3)]), axis=0)[:, None]
        G = np.max(np.stack([cg[k + i] for i in range(2)]), axis=0)[:, None]
        P1, P2, P3 = self.P[:, 0], self.P[:, 1], self.P[:, 2]
        rv = np.max(P1 * np.sqrt(A) / self.v)
        ra = np.max((P2 * A + P1 * B) / self.a)
        rj = np.max(np.sqrt(A) * (P3 * A + 3.0 * P2 * B + P1 * G) / self.j)
        with np.errstate(invalid="ignore"):
            rf = np.nanmax(np.linalg.norm(P1, axis=1) * np.sqrt(A[:, 0]) / self.feed)
        return float(rv), float(ra), float(rj), float(rf)

    def certify(self, alpha: np.ndarray) -> np.ndarray:
        rv, ra, rj, rf = self.ratios(alpha)
        worst = [1.0]
        if rv > 0:
            worst.append(1.0 / max(rv, rf) ** 2)
        if ra > 0:
            worst.append(1.0 / ra)
        if rj > 0:
            worst.append(rj ** (-2.0 / 3.0))
        return alpha * min(worst) * SAFETY


def _solve_hull(prob: _Problem, stats: PlanStats) -> np.ndarray:
    n = prob.n
    solver, nx, ng = hull_solver(n)
    x0 = prob.certify(prob.guess() * prob.alpha_ref) / prob.alpha_ref  # a feasible start
    x0[1:-1] = np.maximum(x0[1:-1], X_MIN)
    _, db, dg = operators(n)
    k = np.arange(n)
    A0 = np.max(np.stack([x0[k + i] for i in range(4)]), axis=0)
    B0 = np.max(np.stack([np.abs(db @ x0)[k + i] for i in range(3)]), axis=0)
    G0 = np.max(np.stack([np.abs(dg @ x0)[k + i] for i in range(2)]), axis=0)
    lbx = np.concatenate([np.r_[0.0, np.full(n + 1, X_MIN), 0.0], np.full(n, X_MIN), np.zeros(2 * n)])
    ubx = np.concatenate([prob.ub, np.full(3 * n, np.inf)])
    ubx[0] = ubx[n + 2] = 0.0
    t0 = time.perf_counter()
    sol = solver(x0=np.concatenate([x0, A0, B0, G0]), p=prob.hull_params(), lbx=lbx, ubx=ubx,
                 lbg=-np.inf, ubg=0.0)
    stats.solve_s += time.perf_counter() - t0
    stats.lp_solves += 1
    stats.iterations += int(solver.stats().get("iter_count", 0))
    x = np.asarray(sol["x"]).ravel()[:n + 3]
    ok = solver.stats().get("success", False) and np.all(np.isfinite(x)) and np.all(x[1:-1] > 0)
    if not ok:
        stats.fallbacks.append({"line": prob.path.subs[0].seg.line,
                                "reason": f"IPOPT: {solver.stats().get('return_status')}; used the scaled guess"})
        x = x0
    x = np.clip(x, 0.0, None)
    x[0] = x[-1] = 0.0
    return prob.certify(x * prob.alpha_ref)


def _grid_params(prob: _Problem) -> np.ndarray:
    n, r = prob.n, prob.alpha_ref
    wk = np.arange(1, n) / n
    _, s1, s2, s3 = prob.path.derivatives(wk)
    feed = np.array([min(prob.path.feed_of_range(w, w) , math.inf) for w in wk])
    pf = np.where(np.isfinite(feed), np.sum(s1**2, axis=1) * r / np.where(np.isfinite(feed), feed, 1.0) ** 2, 0.0)
    q = r**1.5 / prob.j
    rows = np.hstack([s1**2 * r / prob.v**2, pf[:, None], s2 * r / prob.a, s1 * r / prob.a,
                      s3 * q, 3.0 * s2 * q, s1 * q])
    return rows.ravel()


def _solve_grid(prob: _Problem, stats: PlanStats) -> np.ndarray:
    n = prob.n
    solver, nx, ng = grid_solver(n)
    lbg, ubg = grid_bounds(n)
    x0 = prob.guess() * 1e-2
    lbx = np.r_[0.0, np.full(n + 1, X_MIN), 0.0]
    ubx = np.r_[0.0, np.full(n + 1, np.inf), 0.0]
    t0 = time.perf_counter()
    sol = solver(x0=x0, p=_grid_params(prob), lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
    stats.solve_s += time.perf_counter() - t0
    stats.lp_solves += 1
    x = np.asarray(sol["x"]).ravel()
    if not (solver.stats().get("success", False) and np.all(np.isfinite(x)) and np.all(x[1:-1] > 0)):
        stats.fallbacks.append({"line": prob.path.subs[0].seg.line,
                                "reason": f"IPOPT (grid): {solver.stats().get('return_status')}"})
        return prob.certify(prob.guess() * prob.alpha_ref)
    x = np.clip(x, 0.0, None)
    return x * prob.alpha_ref  # not certified: that is the point of the baseline


def plan_exact(program: Program, config: MachineConfig, *, method: str = "hull",
               n_spans: int | None = None) -> PlanResult:
    """Plan the programmed path exactly; every piece starts and ends at rest.

    ``method``: "hull" (guaranteed limits, the product) or "grid" (the STOTG baseline).
    ``n_spans``: knot spans N of alpha per smooth piece (default from length and turning).
    """
    if method not in ("hull", "grid"):
        raise ConfigError(f"exact method must be 'hull' or 'grid', got {method!r}")
    if n_spans is not None and not (MIN_SPANS <= int(n_spans) <= MAX_SPANS):
        raise ConfigError(f"n_spans = {n_spans} is out of range: expected {MIN_SPANS} <= N <= {MAX_SPANS}")
    t_start = time.perf_counter()
    chains = smooth_chains(program)
    if not chains:
        raise GcodetrajError("the program has no motion to plan", SourceSpot(program.file))
    limits = config.limits.arrays()
    stats = ExactStats(pieces=len(chains))
    out = []
    for chain in chains:
        out.extend(_plan_chain(chain, limits, method, n_spans, stats, program.file))
    stats.windows = len(chains)
    stats.wall_s = time.perf_counter() - t_start
    return PlanResult(Trajectory(out), stats)


def _plan_chain(chain: Chain, limits, method, n_spans, stats, file) -> list:
    v, a, _ = limits
    probe = SmoothPath(chain, Ease(0.25))
    n = int(n_spans) if n_spans is not None else default_spans(probe, float(v.min()), float(a.min()))
    path = SmoothPath(chain, Ease(min(0.5, EASE_SPANS / n)))
    prob = _Problem(path, n, limits)
    if not np.all(np.isfinite(prob.P)):
        line = chain.subs[0].seg.line
        raise InfeasibleError(f"the path derivatives are unbounded at line {line}", SourceSpot(file, line))
    alpha = _solve_hull(prob, stats) if method == "hull" else _solve_grid(prob, stats)
    piece = PathPiece(path, alpha)
    pieces = [piece]
    if chain.dwell_after > 0:
        pieces.append(TrajectoryPiece.dwell(chain.subs[-1].seg.at(np.array([chain.subs[-1].u1]))[0],
                                            chain.dwell_after, chain.stop_line))
    return pieces
