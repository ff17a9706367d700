"""Time-jerk trade-off along one smooth curve (thesis ch. 3): `gcodetraj pareto`. Entry call: plan_pareto.

The path s(u) (u in [0, 1]) is kept exactly; its timing is a degree-5 B-spline u(tau) in
normalised time tau = t / t_f (clamped uniform knots, ``n_ctrl`` control points c) with an
unknown t_f. Rest at both ends: u(0) = 0, u(1) = 1, u' = u'' = 0 there (c_0..c_2 = 0,
c_n-3..c_n-1 = 1). Monotone: the u' control points are >= 0.

Limits (per axis k, rigorous everywhere; METHOD.md erratum 5 for the jerk term), per knot
span i of u(tau): m_r,i >= |Bezier control points of u^(r)| on the span (so m_r,i bounds
|d^r u / d tau^r| there) and S_r,i >= max |s^(r)_k| over the u-range the span covers (the
hull of its Bezier points of u), from ``derivative_bounds`` (control points, never samples):

    S_1 m_1                                <= v_k t_f
    S_2 m_1^2 + S_1 m_2                    <= a_k t_f^2
    S_3 m_1^3 + 3 S_2 m_1 m_2 + S_1 m_3    <= j_k t_f^3
    ||S_1|| m_1                            <= F t_f          (programmed feed, erratum 9)

The S_r,i depend on the solution, so they are NLP parameters: solve, take each span's u-range,
bound the path over it, re-solve until the solution meets the bounds of its own ranges
(MAX_RESOLVE solves at most). Then the bounds are re-evaluated from the numbers and t_f is
stretched if anything (a solver tolerance, an unfinished re-solve) left a ratio above 1
(every bound falls with t_f at fixed c), so the guarantee never rests on IPOPT.

Objectives: F_1 = t_f, F_2 = J = int_0^t_f ||jerk||^2 dt = t_f^-5 int_0^1 ||g(tau)||^2 dtau,
g = s''' u'^3 + 3 s'' u' u'' + s' u'''. In the NLP s', s'', s''' are cubic-spline
interpolants of the exact path derivatives (the objective only; limits use the hull bounds),
and J is integrated with Gauss-Legendre per span; the reported J of each point is recomputed
from the exact path derivatives (dense Gauss-Legendre).

Front: NNC (thesis 2.3.1, (2.29)-(2.34)) with anchors min t_f (omega = 0) and min J at
t_f <= t_max (omega = 1), divide and conquer (2.3.2, (2.35)) until new points are
insignificant (P_limit); knee = point nearest the origin in normalised objective space.
One nlpsol is built per problem and reused for every point with parameters.

Baseline ``reparam="linear"`` (thesis (3.35)-(3.36)): u = lambda t along a curve refitted
with s' = s'' = 0 at its ends (pareto_path.py). lambda <= the (3.36) bound taken per axis from
the rigorous whole-curve bounds; t_f = 1 / lambda and J = t_f^-5 int_0^1 ||s'''||^2 du, so the
front over t_f in [1 / lambda_max, t_max] is in closed form; the same NNC weights and divide
and conquer pick its points, so both fronts have the same meaning of omega.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from gcodetraj.errors import GcodetrajError, InfeasibleError
from gcodetraj.limits import Limits
from gcodetraj.numerics import CHECK_SLACK, ROUNDING, TINY
from gcodetraj.spline.bspline import (
    basis_matrix,
    bezier_pieces,
    clamped_knots,
    derivative_operator,
)

DEGREE = 5
N_CTRL = 16
GL_NLP = 6  # Gauss-Legendre points per span in the NLP objective
GL_EXACT = 16  # ... in the reported J
INTERP_POINTS = 801
P_LIMIT = 0.01
MAX_DEPTH = 6
MAX_RESOLVE = 8  # solves per point, each with the path bounds of the last solution's u-ranges
RESOLVE_TOL = 1e-6  # ... until the solution needs at most this much more time under its own bounds
MARK_GRID = 20001  # tau grid on which source-line marks are placed
LINEAR_CUTS = 64  # u-ranges the linear baseline's whole-curve bounds are taken over
SAFETY = 1.0 - CHECK_SLACK  # constraints aim a hair inside the limits


@dataclass
class ParetoPoint:
    omega: float
    t_f: float
    jerk_integral: float
    ctrl: np.ndarray
    stretched: float = 1.0  # t_f / solver's t_f (>= 1)
    status: str = ""

    def to_json(self, norm=None) -> dict:
        out = {"omega": self.omega, "t_f": self.t_f, "jerk_integral": self.jerk_integral,
               "ctrl": self.ctrl.tolist(), "stretch": self.stretched, "solver_status": self.status}
        if norm is not None:
            out["normalised"] = list(norm)
        return out


class ReparamPiece:
    """s(u(t/t_f)) as a Trajectory piece (see trajectory.py): ``duration``, ``line_marks``, ``evaluate``."""

    degree = None  # not a B-spline piece

    def __init__(self, seg, ctrl: np.ndarray, t_f: float, u_marks=None):
        self.seg, self.ctrl, self.duration = seg, np.asarray(ctrl, float), float(t_f)
        self.knots = clamped_knots(DEGREE, len(self.ctrl))
        self.line_marks = ((0.0, seg.line),) if not u_marks else self._tau_marks(u_marks)

    def _tau_marks(self, u_marks):
        """(u, line) marks (a fitted G1 chain: each move from its first via-point on) as (tau, line)."""
        tau = np.linspace(0.0, 1.0, MARK_GRID)
        u = np.maximum.accumulate(basis_matrix(self.knots, DEGREE, tau) @ self.ctrl)
        at = np.clip(np.searchsorted(u, [m[0] for m in u_marks], side="left"), 0, MARK_GRID - 1)
        return tuple((0.0 if k == 0 else float(tau[i]), line) for k, (i, (_, line)) in enumerate(zip(at, u_marks)))

    def u_derivs(self, tau):
        tau = np.clip(np.asarray(tau, float), 0.0, 1.0)
        return [basis_matrix(self.knots, DEGREE, tau, r) @ self.ctrl / self.duration**r for r in range(4)]

    def evaluate(self, t_local) -> np.ndarray:
        u0, u1, u2, u3 = self.u_derivs(np.asarray(t_local, float) / self.duration)
        u0 = np.clip(u0, 0.0, 1.0)
        s = [self.seg.at(u0, r) for r in range(4)]
        u1, u2, u3 = u1[:, None], u2[:, None], u3[:, None]
        return np.stack([s[0], s[1] * u1, s[2] * u1**2 + s[1] * u2,
                         s[3] * u1**3 + 3.0 * s[2] * u1 * u2 + s[1] * u3])


@dataclass
class ParetoResult:
    seg: object
    points: list  # ParetoPoint, sorted by t_f
    knee: ParetoPoint
    chosen: ParetoPoint
    t_max: float
    bounds: np.ndarray
    stats: dict = field(default_factory=dict)

    def normalised(self, p: ParetoPoint):
        return _normalise(p, self.stats["utopia"], self.stats["nadir"])

    def trajectory(self, u_marks=None):
        from gcodetraj.trajectory import Trajectory

        return Trajectory([ReparamPiece(self.seg, self.chosen.ctrl, self.chosen.t_f, u_marks)])


def _normalise(p, utopia, nadir):
    return ((p.t_f - utopia[0]) / max(nadir[0] - utopia[0], TINY),
            (p.jerk_integral - utopia[1]) / max(nadir[1] - utopia[1], TINY))


def _greville(n_ctrl: int) -> np.ndarray:
    """Control points of u(tau) = tau (linear precision of B-splines)."""
    knots = clamped_knots(DEGREE, n_ctrl)
    return np.array([np.mean(knots[i + 1:i + DEGREE + 1]) for i in range(n_ctrl)])


class _Problem:
    """One NLP, built once; every point of the front is a call with other parameters and bounds."""

    def __init__(self, seg, limits: Limits, n_ctrl: int = N_CTRL):
        import casadi as ca

        self.seg, self.limits, self.n = seg, limits, n_ctrl
        n, p = n_ctrl, DEGREE
        if n < 2 * 3 + 1:
            raise GcodetrajError(f"u(t) needs at least 7 control points, got {n}")
        self.knots = knots = clamped_knots(p, n)
        self.bounds = np.asarray(seg.derivative_bounds(0.0, 1.0), float)[:3]  # whole curve: (order 1..3, axis)
        self.feed = float(seg.feed) if np.isfinite(seg.feed) else np.inf
        # span-wise Bezier operators of u (its range) and of u', u'', u''' (in tau)
        self.bez0 = bezier_pieces(np.eye(n), knots, p)
        self.bez = []
        for r in (1, 2, 3):
            dop = derivative_operator(knots, p, r)
            self.bez.append(bezier_pieces(dop, knots[r:len(knots) - r], p - r))  # (spans, p-r+1, n)
        self.n_spans = ns = self.bez[0].shape[0]
        self.d1 = derivative_operator(knots, p, 1)
        self.free = np.arange(3, n - 3)
        nf = len(self.free)

        x = ca.SX.sym("x", nf + 1 + 3 * ns)
        cf, T = x[:nf], x[nf]
        m1, m2, m3 = x[nf + 1:nf + 1 + ns], x[nf + 1 + ns:nf + 1 + 2 * ns], x[nf + 1 + 2 * ns:]
        c = ca.vertcat(ca.DM.zeros(3), cf, ca.DM.ones(3))
        par = ca.SX.sym("par", 7 + 9 * ns)  # wT, wJ, Tlo, Thi, Jlo, Jhi, nnc_rhs, then S[order, axis, span]
        S = [[par[7 + (3 * r + k) * ns:7 + (3 * r + k + 1) * ns] for k in range(3)] for r in range(3)]
        g, lbg, ubg = [], [], []

        def add(expr, lo, hi):
            g.append(expr)
            lbg.extend([lo] * expr.shape[0])
            ubg.extend([hi] * expr.shape[0])

        add(ca.mtimes(ca.DM(self.d1), c), 0.0, np.inf)  # monotone
        for r, (bz, m) in enumerate(zip(self.bez, (m1, m2, m3))):
            for s in range(ns):
                e = ca.mtimes(ca.DM(bz[s]), c)
                add(m[s] - e, 0.0, np.inf)
                if r > 0:
                    add(m[s] + e, 0.0, np.inf)
        v, a, j = (np.asarray(q, float) * SAFETY for q in (limits.vmax, limits.amax, limits.jmax))
        for k in range(3):
            if not np.any(self.bounds[:, k] > 0):
                continue  # an axis the path never moves
            S1, S2, S3 = S[0][k], S[1][k], S[2][k]
            add(S1 * m1 - v[k] * T, -np.inf, 0.0)
            add(S2 * m1**2 + S1 * m2 - a[k] * T**2, -np.inf, 0.0)
            add(S3 * m1**3 + 3 * S2 * m1 * m2 + S1 * m3 - j[k] * T**3, -np.inf, 0.0)
        if np.isfinite(self.feed):
            speed = ca.sqrt(S[0][0]**2 + S[0][1]**2 + S[0][2]**2)
            add(speed * m1 - self.feed * SAFETY * T, -np.inf, 0.0)

        # objective: J with interpolated path derivatives
        xg, wg = np.polynomial.legendre.leggauss(GL_NLP)
        br = np.unique(knots)
        tq = (br[:-1, None] + (br[1:] - br[:-1])[:, None] * 0.5 * (xg + 1)).ravel()
        wq = ((br[1:] - br[:-1])[:, None] * 0.5 * wg).ravel()
        B = [ca.DM(basis_matrix(knots, p, tq, r)) for r in range(4)]
        uq = [ca.mtimes(b, c) for b in B]
        ugrid = np.linspace(0.0, 1.0, INTERP_POINTS)
        axes = [k for k in range(3) if np.any(self.bounds[:, k] > 1e-9)]
        vals = np.concatenate([seg.at(ugrid, r)[:, axes] for r in (1, 2, 3)], axis=1)  # (grid, 3 * na)
        na = len(axes)
        interp = ca.interpolant("path_derivs", "bspline", [ugrid.tolist()], vals.ravel().tolist())
        uc = ca.fmin(ca.fmax(uq[0], 0.0), 1.0)
        sv = interp.map(len(tq))(uc.T)  # (3 * na, nq), one call node for every node
        gq = 0
        for i in range(na):
            s1, s2, s3 = sv[i, :].T, sv[na + i, :].T, sv[2 * na + i, :].T
            gk = s3 * uq[1]**3 + 3 * s2 * uq[1] * uq[2] + s1 * uq[3]
            gq = gq + ca.dot(ca.DM(wq), gk**2)
        J = gq / T**5
        Tn = (T - par[2]) / (par[3] - par[2])
        Jn = (J - par[4]) / (par[5] - par[4])
        add(Tn - Jn - par[6], -np.inf, np.inf)  # NNC row: its upper bound is set per call
        self.lbg, self.ubg = np.array(lbg), np.array(ubg)
        f = par[0] * T + par[1] * Jn
        nlp = {"x": x, "p": par, "f": f, "g": ca.vertcat(*g)}
        opts = {"ipopt.print_level": 0, "print_time": 0, "ipopt.sb": "yes", "ipopt.max_iter": 3000,
                "ipopt.tol": 1e-9, "ipopt.constr_viol_tol": 1e-10}
        self.solver = ca.nlpsol("pareto", "ipopt", nlp, opts)
        self.nx = x.shape[0]
        self.calls = 0
        self.resolves = 0

    # --- helpers on numbers -----------------------------------------------------------
    def ctrl_of(self, xv):
        return np.concatenate([np.zeros(3), xv[:len(self.free)], np.ones(3)])

    def maxima(self, c):
        """Per span: max |u'|, |u''|, |u'''| from the Bezier points (in tau)."""
        return [np.max(np.abs(np.einsum("spn,n->sp", bz, c)), axis=1) for bz in self.bez]

    def span_bounds(self, c) -> np.ndarray:
        """(order 1..3, axis, span): bounds of |s^(r)_k| over each span's u-range (hull of u's Bezier points)."""
        pts = np.clip(np.einsum("spn,n->sp", self.bez0, c), 0.0, 1.0)
        return np.stack([self.seg.derivative_bounds(float(lo), float(hi))[:3]
                         for lo, hi in zip(pts.min(axis=1), pts.max(axis=1))], axis=2)

    def needed_T(self, c, S=None) -> float:
        """Smallest t_f at which the hull bounds of ``c`` meet every limit (rigorous with S of c's own ranges)."""
        m1, m2, m3 = self.maxima(c)
        S1, S2, S3 = self.span_bounds(c) if S is None else S
        L = self.limits
        T = 0.0
        for k in range(3):
            T = max(T, np.max(S1[k] * m1) / L.vmax[k])
            T = max(T, np.sqrt(np.max(S2[k] * m1**2 + S1[k] * m2) / L.amax[k]))
            T = max(T, np.cbrt(np.max(S3[k] * m1**3 + 3 * S2[k] * m1 * m2 + S1[k] * m3) / L.jmax[k]))
        if np.isfinite(self.feed):
            T = max(T, np.max(np.linalg.norm(S1, axis=0) * m1) / self.feed)
        return float(T)

    def x_of(self, c, T):
        m1, m2, m3 = self.maxima(c)
        return np.concatenate([c[self.free], [T], m1, m2, m3])

    def exact_J(self, c, T) -> float:
        piece = ReparamPiece(self.seg, c, T)
        xg, wg = np.polynomial.legendre.leggauss(GL_EXACT)
        br = np.unique(self.knots)
        tq = (br[:-1, None] + (br[1:] - br[:-1])[:, None] * 0.5 * (xg + 1)).ravel()
        wq = ((br[1:] - br[:-1])[:, None] * 0.5 * wg).ravel()
        jerk = piece.evaluate(tq * T)[3]
        return float(T * np.dot(wq, np.sum(jerk**2, axis=1)))

    def solve(self, warm, par, t_max, nnc: bool, omega: float) -> ParetoPoint:
        """One point from the warm start ``warm`` (a ParetoPoint), re-solved until its path bounds hold."""
        lbx = np.full(self.nx, -np.inf)
        ubx = np.full(self.nx, np.inf)
        nf = len(self.free)
        lbx[nf], ubx[nf] = 1e-6, t_max
        lbx[nf + 1:] = 0.0
        ubg = self.ubg.copy()
        ubg[-1] = 0.0 if nnc else np.inf
        c, T_solver = warm.ctrl, min(warm.t_f, t_max)
        S = self.span_bounds(c)
        for _ in range(MAX_RESOLVE):
            sol = self.solver(x0=self.x_of(c, T_solver), p=np.concatenate([par, S.ravel()]),
                              lbx=lbx, ubx=ubx, lbg=self.lbg, ubg=ubg)
            self.calls += 1
            status = self.solver.stats()["return_status"]
            xv = np.asarray(sol["x"]).ravel()
            c = self.ctrl_of(xv)
            if status not in ("Solve_Succeeded", "Solved_To_Acceptable_Level") or np.min(self.d1 @ c) < -1e-7:
                raise InfeasibleError(f"IPOPT did not solve the point omega = {omega:g}: {status}")
            T_solver = float(xv[nf])
            S = self.span_bounds(c)  # the solution's own u-ranges
            if self.needed_T(c, S) <= T_solver * (1.0 + RESOLVE_TOL):
                break  # the stretch below covers what is left
            self.resolves += 1
        T = max(T_solver, self.needed_T(c, S))  # never rely on the solver or on the re-solve converging
        return ParetoPoint(omega, T, self.exact_J(c, T), c, T / T_solver, status)


def _front(a1, a2, at, utopia, nadir, p_limit, progress=None):
    """Divide and conquer between the anchors; ``at(omega, warm)`` solves one point. Returns (points, failed)."""

    def significant(new, old):
        a, b = _normalise(new, utopia, nadir), _normalise(old, utopia, nadir)
        return min(abs(a[0] - b[0]), abs(a[1] - b[1])) >= p_limit

    points, failed, todo = [a1, a2], [], [(a1, a2, 1)]
    done = 0
    while todo:
        if progress is not None:
            progress(done, done + len(todo))
        done += 1
        lo, hi, depth = todo.pop()
        om = 0.5 * (lo.omega + hi.omega)
        tries = []
        for warm in (lo, hi):  # the problem is not convex: start from both neighbours, keep the better
            try:
                tries.append(at(om, warm))
            except InfeasibleError as e:
                failed.append({"omega": om, "error": str(e)})
        if not tries:
            continue
        new = min(tries, key=lambda q: _normalise(q, utopia, nadir)[1])
        if significant(new, lo) and significant(new, hi):
            points.append(new)
            if depth < MAX_DEPTH:
                todo += [(lo, new, depth + 1), (new, hi, depth + 1)]
    if progress is not None:
        progress(done, done)
    return points, failed


def _finish(seg, points, at, omega, t_max, bounds, stats) -> ParetoResult:
    """Keep the non-dominated points (t_f up, J down); pick the knee and the chosen point."""
    utopia, nadir = stats["utopia"], stats["nadir"]
    front = []
    for q in sorted(points, key=lambda q: (q.t_f, q.jerk_integral)):
        if not front or q.jerk_integral < front[-1].jerk_integral:
            front.append(q)
    knee = min(front, key=lambda q: np.hypot(*_normalise(q, utopia, nadir)))
    chosen = knee
    if omega is not None:
        if not 0.0 <= omega <= 1.0:
            raise GcodetrajError(f"--omega must be in [0, 1], got {omega:g}")
        hit = [q for q in points if abs(q.omega - omega) < ROUNDING]
        chosen = hit[0] if hit else at(omega, min(points, key=lambda q: abs(q.omega - omega)))
    stats["dropped_dominated"] = len(points) - len(front)
    return ParetoResult(seg, front, knee, chosen, t_max, bounds, stats)


def plan_pareto(seg, limits: Limits, t_max: float | None = None, omega: float | None = None,
                n_ctrl: int = N_CTRL, p_limit: float = P_LIMIT, reparam: str = "bspline",
                progress=None) -> ParetoResult:
    """The front, its knee, and the chosen point (``omega`` if given, else the knee).

    ``progress(done, total)``, if given, counts the front's intervals: those bisected so far
    against those plus the ones still waiting (the total grows as the front is refined)."""
    import time

    if reparam == "linear":
        return _plan_linear(seg, limits, t_max, omega, p_limit, progress)
    t0 = time.perf_counter()
    prob = _Problem(seg, limits, n_ctrl)
    c0 = np.clip(_greville(n_ctrl), 0.0, 1.0)
    c0[:3], c0[-3:] = 0.0, 1.0
    T0 = prob.needed_T(c0)
    start = ParetoPoint(0.0, T0 * 1.01, 0.0, c0)
    # anchor 1: minimum time (J free)
    a1 = prob.solve(start, [1.0, 0.0, 0.0, 1.0, 0.0, 1.0, 0.0], max(T0 * 1.01, t_max or 0.0), False, 0.0)
    if t_max is None:
        t_max = 2.0 * a1.t_f
    if t_max < a1.t_f * (1 + 1e-6):
        raise InfeasibleError(f"--tmax {t_max:g} s is not above the minimum motion time {a1.t_f:.6g} s")
    # lexicographic anchor 1: the least J among the minimum-time solutions (the nadir's J)
    try:
        a1 = prob.solve(a1, [0.0, 1.0, 0.0, 1.0, 0.0, max(a1.jerk_integral, TINY), 0.0], a1.t_f, False, 0.0)
    except InfeasibleError:
        pass
    # anchor 2: minimum jerk integral within t_max
    a2 = prob.solve(a1, [0.0, 1.0, 0.0, 1.0, 0.0, max(a1.jerk_integral, TINY), 0.0], t_max, False, 1.0)
    utopia = (a1.t_f, a2.jerk_integral)
    nadir = (t_max, a1.jerk_integral)

    def at(om, warm):
        return prob.solve(warm, [0.0, 1.0, utopia[0], nadir[0], utopia[1], nadir[1], 2.0 * om - 1.0],
                          t_max, True, om)

    points, failed = _front(a1, a2, at, utopia, nadir, p_limit, progress)
    stats = {"reparam": "bspline", "utopia": utopia, "nadir": nadir, "failed": failed, "n_ctrl": n_ctrl,
             "degree": DEGREE, "p_limit": p_limit, "n_spans": prob.n_spans}
    result = _finish(seg, points, at, omega, t_max, prob.bounds, stats)
    stats.update({"nlp_solves": prob.calls, "resolves": prob.resolves, "wall_time_s": time.perf_counter() - t0,
                  "chosen_span_bounds": prob.span_bounds(result.chosen.ctrl).tolist()})
    return result


def _plan_linear(seg, limits: Limits, t_max, omega, p_limit, progress=None) -> ParetoResult:
    """u = lambda t (thesis (3.35)-(3.36)): the front of t_f = 1 / lambda in closed form."""
    import time

    t0 = time.perf_counter()
    cuts = np.linspace(0.0, 1.0, LINEAR_CUTS + 1)  # the hull bound tightens on short ranges; each is rigorous
    S1, S2, S3 = np.max([seg.derivative_bounds(a, b)[:3] for a, b in zip(cuts[:-1], cuts[1:])], axis=0)
    # (3.36) per axis, rigorous: t_f = 1 / lambda >= S_1 / v, sqrt(S_2 / a), cbrt(S_3 / j), and ||S_1|| / F
    t_min = float(max(np.max(S1 / limits.vmax), np.sqrt(np.max(S2 / limits.amax)), np.cbrt(np.max(S3 / limits.jmax)),
                      np.linalg.norm(S1) / seg.feed if np.isfinite(seg.feed) else 0.0))
    t_max = 2.0 * t_min if t_max is None else t_max
    if t_max < t_min * (1 + 1e-6):
        raise InfeasibleError(f"--tmax {t_max:g} s is not above the linear reparameterisation's time {t_min:.6g} s")
    br = np.unique(seg.knots)
    xg, wg = np.polynomial.legendre.leggauss(8)  # exact for ||s'''||^2 on each polynomial span (degree 4)
    uq = (br[:-1, None] + (br[1:] - br[:-1])[:, None] * 0.5 * (xg + 1)).ravel()
    wq = ((br[1:] - br[:-1])[:, None] * 0.5 * wg).ravel()
    C = float(np.dot(wq, np.sum(seg.at(uq, 3)**2, axis=1)))
    ctrl = _greville(N_CTRL)

    def point(om, T):
        return ParetoPoint(om, float(T), C / T**5, ctrl, 1.0, "closed form")

    a1, a2 = point(0.0, t_min), point(1.0, t_max)
    utopia, nadir = (t_min, a2.jerk_integral), (t_max, a1.jerk_integral)

    def at(om, warm):
        lo, hi = t_min, t_max  # T~ - J~ rises from -1 to 1 with T: bisect for the NNC point
        for _ in range(200):
            mid = 0.5 * (lo + hi)
            tn, jn = _normalise(point(om, mid), utopia, nadir)
            lo, hi = (mid, hi) if tn - jn < 2.0 * om - 1.0 else (lo, mid)
        return point(om, hi)

    points, failed = _front(a1, a2, at, utopia, nadir, p_limit, progress)
    stats = {"reparam": "linear", "lambda": 1.0 / t_min, "utopia": utopia, "nadir": nadir, "failed": failed,
             "n_ctrl": N_CTRL, "degree": DEGREE, "p_limit": p_limit, "n_spans": N_CTRL - DEGREE,
             "nlp_solves": 0, "resolves": 0}
    result = _finish(seg, points, at, omega, t_max, np.vstack([S1, S2, S3]), stats)
    stats["wall_time_s"] = time.perf_counter() - t0
    return result
