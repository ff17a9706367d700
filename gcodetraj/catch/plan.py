"""Reduced-impact catching for a planar 3-link arm (thesis 5.4, (5.20)-(5.26)).

Each joint is one degree-5 (6th-order) clamped B-spline over normalised time u = t / T,
T = t_c + t_d, with inner knots tau2/2 and (tau2 + 1)/2, tau2 = t_c / T, tau3 = 1 (5.24)-(5.25).
Its 8 control points are fixed by the 8 conditions of (5.26): initial q, q', q''; catch q, q'
(inverse kinematics, Jacobian); final q (IK of (5.20)) at rest, q' = q'' = 0. So for a given
t_d the trajectory is one 8x8 linear solve, and the thesis problem min ||F|| = m ||v_c|| / t_d
is "the largest feasible t_d". We find it by a scan of (0, t_ws] (t_ws: where (5.20) leaves the
workspace) and bisection at the last feasible-to-infeasible change. No NLP is needed, so no
casadi: IPOPT on one variable with a non-convex feasible set could stop at a local answer.

Limits hold everywhere by the hull: |q'(t)| <= max|c'| / T, |q''(t)| <= max|c''| / T^2, where
c', c'' are the Bezier points, per knot span, of the derivative control points in u
(derivative_operator, then bezier_pieces); joint ranges through the position control points.

Redundancy: the orientation phi at the catch is given, or chosen to minimise the joint effort
(travel to the catch and catch velocity, scaled by the joint velocity limits, see _least_motion);
it is held through the deceleration (phi_dot = 0 at the catch, phi_f = phi_c), so the gripper
does not turn while it holds the object.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from gcodetraj.catch import kinematics
from gcodetraj.catch.spec import CatchSpec
from gcodetraj.errors import InfeasibleError, VerificationError
from gcodetraj.numerics import CHECK_SLACK, ROUNDING
from gcodetraj.spline.bspline import basis_matrix, bezier_pieces, derivative_operator

DEGREE = 5
SCAN_POINTS = 400  # grid over (0, t_ws]; feasible islands narrower than t_ws / 400 above it could be missed
BISECT_STEPS = 60
SINGULAR_SIN_Q2 = 1e-4  # |sin q2| below this: the arm is stretched or folded, J is not invertible


@dataclass(frozen=True)
class ConstraintCheck:
    """One constraint at one t_d: ratio <= 1 holds."""

    name: str
    ratio: float
    detail: str


@dataclass(frozen=True)
class _Eval:
    t_d: float
    checks: tuple[ConstraintCheck, ...]
    knots: np.ndarray | None = None
    ctrl: np.ndarray | None = None
    q_f: np.ndarray | None = None
    p_f: np.ndarray | None = None

    @property
    def ok(self) -> bool:
        return all(c.ratio <= 1.0 for c in self.checks)

    @property
    def worst(self) -> ConstraintCheck:
        return max(self.checks, key=lambda c: c.ratio)


@dataclass(frozen=True)
class CatchPose:
    phi: float
    q: np.ndarray
    dq: np.ndarray


@dataclass(frozen=True)
class CatchResult:
    spec: CatchSpec
    pose: CatchPose
    t_d: float
    knots: np.ndarray
    ctrl: np.ndarray  # (8, 3) joint control points in normalised time
    q_f: np.ndarray
    p_f: np.ndarray
    active: str  # the constraint that stops a longer t_d
    checks: tuple[ConstraintCheck, ...] = field(default=())

    @property
    def t_c(self) -> float:
        return self.spec.catch.time

    @property
    def duration(self) -> float:
        return self.t_c + self.t_d

    @property
    def force(self) -> np.ndarray:
        """(5.21) with v_f = 0: F = -m v_c / t_d, N."""
        return -self.spec.object.mass * np.asarray(self.spec.catch.velocity) / self.t_d

    def at(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """q, dq, ddq (len(t), 3) in time; t in [0, duration]."""
        u = np.clip(np.atleast_1d(np.asarray(t, dtype=float)) / self.duration, 0.0, 1.0)
        T = self.duration
        return tuple(basis_matrix(self.knots, DEGREE, u, r) @ self.ctrl / T**r for r in range(3))

    def hull_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Guaranteed max |dq|, |ddq| per joint (derivative control points)."""
        return _hull(self.knots, self.ctrl, self.duration)

    def sample(self, period: float) -> tuple[np.ndarray, np.ndarray]:
        """Row times and columns q1..q3, dq1..dq3, ddq1..ddq3, x, y, vx, vy."""
        from gcodetraj.emit.sample import sample_times

        t = sample_times(self.duration, period)
        q, dq, ddq = self.at(t)
        links = self.spec.arm.links
        cols = np.column_stack([q, dq, ddq, kinematics.fk(links, q), kinematics.fk_velocity(links, q, dq)])
        return t, cols

    def report(self, sampled_cols: np.ndarray | None = None) -> dict:
        vmax, amax = np.array(self.spec.arm.vmax), np.array(self.spec.arm.amax)
        vb, ab = self.hull_bounds()
        out = {
            "format": "gcodetraj-catch-report-1",
            "catch_time_s": self.t_c,
            "decel_time_s": self.t_d,
            "duration_s": self.duration,
            "impact_force_N": float(np.linalg.norm(self.force)),
            "impact_force_xy_N": self.force.tolist(),
            "object_mass_kg": self.spec.object.mass,
            "catch_orientation_rad": self.pose.phi,
            "catch_q_rad": self.pose.q.tolist(),
            "catch_dq_rad_s": self.pose.dq.tolist(),
            "final_position_m": self.p_f.tolist(),
            "final_q_rad": self.q_f.tolist(),
            "active_constraint": self.active,
            "joints": {},
        }
        for j in range(3):
            entry = {"vel_ratio": float(vb[j] / vmax[j]), "acc_ratio": float(ab[j] / amax[j]),
                     "vmax_rad_s": float(vmax[j]), "amax_rad_s2": float(amax[j])}
            if sampled_cols is not None:
                entry["vel_ratio_sampled"] = float(np.max(np.abs(sampled_cols[:, 3 + j])) / vmax[j])
                entry["acc_ratio_sampled"] = float(np.max(np.abs(sampled_cols[:, 6 + j])) / amax[j])
            out["joints"][f"q{j + 1}"] = entry
        return out

    def verify(self, cols: np.ndarray) -> None:
        """Dense check of a sampled table and of the catch itself; VerificationError if anything fails."""
        vmax, amax = np.array(self.spec.arm.vmax), np.array(self.spec.arm.amax)
        slack = 1.0 + CHECK_SLACK
        for j in range(3):
            for name, col, lim in (("velocity", 3 + j, vmax[j]), ("acceleration", 6 + j, amax[j])):
                peak = float(np.max(np.abs(cols[:, col])))
                if peak > lim * slack:
                    raise VerificationError(f"joint {j + 1} {name} {peak:.6g} exceeds its limit {lim:g}")
        q, dq, _ = self.at([self.t_c])
        links = self.spec.arm.links
        miss = float(np.hypot(*(kinematics.fk(links, q)[0] - self.spec.catch.position)))
        vmiss = float(np.hypot(*(kinematics.fk_velocity(links, q, dq)[0] - self.spec.catch.velocity)))
        if miss > 1e-9 or vmiss > 1e-9:
            raise VerificationError(f"the arm misses the catch by {miss:.3g} m, {vmiss:.3g} m/s")

    def worst_ratio(self) -> tuple[float, str]:
        vb, ab = self.hull_bounds()
        ratios = {f"joint {j + 1} velocity": vb[j] / self.spec.arm.vmax[j] for j in range(3)}
        ratios |= {f"joint {j + 1} acceleration": ab[j] / self.spec.arm.amax[j] for j in range(3)}
        name = max(ratios, key=ratios.get)
        return float(ratios[name]), name

    def summary(self) -> str:
        ratio, name = self.worst_ratio()
        return (f"catch: t_d = {self.t_d:.6g} s, impact force {np.linalg.norm(self.force):.6g} N, "
                f"worst limit ratio {ratio:.4f} ({name}); t_d limited by {self.active}")


def _hull(knots, ctrl, T):
    """Guaranteed max |q'(t)|, |q''(t)| per joint.

    The derivative control points (derivative_operator) bound the derivative; their Bezier
    points per knot span (bezier_pieces) bound it too and are tighter: with only 3 spans the
    plain B-spline hull overestimates the peak velocity by about 50 %.
    """
    out = []
    for r in (1, 2):
        d = derivative_operator(knots, DEGREE, r) @ ctrl
        pieces = bezier_pieces(d, knots[r:len(knots) - r], DEGREE - r)
        out.append(np.max(np.abs(pieces), axis=(0, 1)) / T**r)
    return out[0], out[1]


def catch_pose(spec: CatchSpec) -> CatchPose:
    """Joint position and velocity at the catch (IK, Jacobian), resolving the redundancy."""
    arm, c = spec.arm, spec.catch
    links, p = arm.links, np.array(c.position)
    q0 = np.array(spec.initial.q)
    if c.orientation is not None:
        phi = c.orientation
        q = kinematics.ik(links, p, phi, arm.elbow, near=q0)
        if q is None:
            excess = kinematics.reach_excess(links, p, phi)
            raise InfeasibleError(
                f"catch point ({p[0]:g}, {p[1]:g}) m with orientation {phi:g} rad is out of reach: "
                f"the wrist point misses the reach of links 1-2 by {excess:.4g} m")
    else:
        phi, q = _least_motion(spec, p, q0)
    if abs(math.sin(q[1])) < SINGULAR_SIN_Q2:
        raise InfeasibleError(f"catch pose is singular (q2 = {q[1]:.6g} rad, elbow straight or folded): "
                              "the catch velocity cannot be mapped to joint velocities; give another catch.orientation")
    dq = np.linalg.solve(kinematics.jacobian(links, q), np.array([*c.velocity, 0.0]))
    return CatchPose(float(phi), q, dq)


def _least_motion(spec: CatchSpec, p, q0) -> tuple[float, np.ndarray]:
    """phi minimising the joint effort to the catch, in units of what each joint can do.

    cost = sum_j ((q_c - q_init) / (vmax t_c))^2 + (dq_c / vmax)^2: the travel and the catch
    velocity together, so poses near a singularity (huge dq_c) are never chosen.
    """
    from scipy.optimize import minimize_scalar

    links, elbow = spec.arm.links, spec.arm.elbow
    vmax, v = np.array(spec.arm.vmax), np.array([*spec.catch.velocity, 0.0])
    phis = np.linspace(-math.pi, math.pi, 721)[:-1]

    def cost(phi):
        q = kinematics.ik(links, p, phi, elbow, near=q0)
        if q is None or abs(math.sin(q[1])) < SINGULAR_SIN_Q2:
            return math.inf
        dq = np.linalg.solve(kinematics.jacobian(links, q), v)
        return float(np.sum(((q - q0) / (vmax * spec.catch.time)) ** 2 + (dq / vmax) ** 2))

    costs = np.array([cost(phi) for phi in phis])
    if not np.isfinite(costs).any():
        r = float(np.hypot(*p))
        raise InfeasibleError(
            f"catch point ({p[0]:g}, {p[1]:g}) m is out of reach: it is {r:.4g} m from the base, "
            f"the arm reaches {max(0.0, links[0] - links[1] - links[2]):.4g} .. {sum(links):.4g} m (links {links})")
    k = int(np.argmin(costs))
    step = phis[1] - phis[0]
    best = minimize_scalar(cost, bounds=(phis[k] - step, phis[k] + step), method="bounded",
                           options={"xatol": 1e-10})
    phi = float(best.x) if best.fun <= costs[k] else float(phis[k])
    return phi, kinematics.ik(links, p, phi, elbow, near=q0)


def workspace_time(spec: CatchSpec) -> tuple[float, str]:
    """Largest t_d keeping (5.20)'s final point in the box, and which side stops it."""
    best, side = math.inf, ""
    for axis, p, v, (lo, hi) in zip("xy", spec.catch.position, spec.catch.velocity,
                                    (spec.workspace.x, spec.workspace.y)):
        if v != 0.0:
            t = ((hi if v > 0 else lo) - p) / (0.5 * v)
            if t < best:
                best, side = t, f"workspace {axis} {'max' if v > 0 else 'min'} ({hi if v > 0 else lo:g} m)"
    return best, side


def _evaluate(spec: CatchSpec, pose: CatchPose, t_d: float) -> _Eval:
    arm, c = spec.arm, spec.catch
    p_f = np.array(c.position) + 0.5 * np.array(c.velocity) * t_d  # (5.20)
    checks = []
    box = ((spec.workspace.x, "x"), (spec.workspace.y, "y"))
    for (lo, hi), axis in box:
        v = p_f[0 if axis == "x" else 1]
        excess = max(lo - v, v - hi)
        checks.append(ConstraintCheck(f"workspace {axis}", 1.0 + excess / (hi - lo),
                            f"final {axis} = {v:.6g} m outside [{lo:g}, {hi:g}] m"))
    q_f = kinematics.ik(arm.links, p_f, pose.phi, arm.elbow, near=pose.q)
    if q_f is None:
        excess = kinematics.reach_excess(arm.links, p_f, pose.phi)
        checks.append(ConstraintCheck("reach", 1.0 + excess / sum(arm.links),
                            f"final point ({p_f[0]:.4g}, {p_f[1]:.4g}) m is out of reach by {excess:.4g} m"))
        return _Eval(t_d, tuple(checks), p_f=p_f)
    T = c.time + t_d
    tau2 = c.time / T
    knots = np.concatenate([np.zeros(DEGREE + 1), [tau2 / 2, (tau2 + 1) / 2], np.ones(DEGREE + 1)])  # (5.25)
    ctrl = _solve_ctrl(spec, pose, knots, tau2, T, q_f)
    vb, ab = _hull(knots, ctrl, T)
    for j in range(3):
        checks.append(ConstraintCheck(f"joint {j + 1} velocity", vb[j] / arm.vmax[j],
                            f"joint {j + 1} velocity bound {vb[j]:.4g} rad/s vs limit {arm.vmax[j]:g} rad/s"))
        checks.append(ConstraintCheck(f"joint {j + 1} acceleration", ab[j] / arm.amax[j],
                            f"joint {j + 1} acceleration bound {ab[j]:.4g} rad/s^2 vs limit {arm.amax[j]:g} rad/s^2"))
    if arm.q_min is not None:
        for j in range(3):
            lo, hi = arm.q_min[j], arm.q_max[j]
            excess = max(lo - ctrl[:, j].min(), ctrl[:, j].max() - hi)
            checks.append(ConstraintCheck(f"joint {j + 1} range", 1.0 + excess / (hi - lo),
                                f"joint {j + 1} spans [{ctrl[:, j].min():.4g}, {ctrl[:, j].max():.4g}] rad "
                                f"(hull) vs range [{lo:g}, {hi:g}] rad"))
    return _Eval(t_d, tuple(checks), knots, ctrl, q_f, p_f)


def _solve_ctrl(spec, pose, knots, tau2, T, q_f) -> np.ndarray:
    """(5.26): 8 conditions on 8 control points, in normalised time (d/du = T d/dt)."""
    u = np.array([0.0, tau2, 1.0])
    b0, b1, b2 = (basis_matrix(knots, DEGREE, u, r) for r in range(3))
    rows = np.array([b0[0], b1[0], b2[0], b0[1], b1[1], b2[2], b1[2], b0[2]])
    ini = spec.initial
    rhs = np.array([ini.q, T * np.array(ini.dq), T**2 * np.array(ini.ddq), pose.q, T * pose.dq,
                    np.zeros(3), np.zeros(3), q_f])
    return np.linalg.solve(rows, rhs)


def plan_catch(spec: CatchSpec, decel_time: float | None = None) -> CatchResult:
    """The catch with the largest feasible t_d (least impact force), or with a forced t_d."""
    pose = catch_pose(spec)
    t_ws, ws_side = workspace_time(spec)
    if decel_time is not None:
        ev = _evaluate(spec, pose, float(decel_time))
        if not ev.ok:
            raise InfeasibleError(f"t_d = {decel_time:g} s is infeasible: {ev.worst.detail}")
        return _result(spec, pose, ev, "forced")
    if not t_ws > 0.0:
        raise InfeasibleError(f"the object leaves the workspace at the catch point ({ws_side}): no room to decelerate")
    # shrink by ROUNDING so rounding never puts the last final point a hair outside the box
    grid = t_ws * (1.0 - ROUNDING) * np.arange(1, SCAN_POINTS + 1) / SCAN_POINTS
    evals = [_evaluate(spec, pose, t) for t in grid]
    ok = [k for k, e in enumerate(evals) if e.ok]
    if not ok:
        raise InfeasibleError(_infeasible_message(spec, evals, t_ws))
    k = ok[-1]
    if k == len(grid) - 1:
        return _result(spec, pose, evals[k], ws_side)
    lo, hi = evals[k], evals[k + 1]
    for _ in range(BISECT_STEPS):
        mid = _evaluate(spec, pose, 0.5 * (lo.t_d + hi.t_d))
        lo, hi = (mid, hi) if mid.ok else (lo, mid)
        if hi.t_d - lo.t_d <= ROUNDING * hi.t_d:
            break
    return _result(spec, pose, lo, hi.worst.name)


def _infeasible_message(spec, evals, t_ws) -> str:
    # Rank by the joint limits where the spline exists: reach failures only say where the final point is.
    solved = [e for e in evals if e.ctrl is not None] or evals
    best = min(solved, key=lambda e: e.worst.ratio)
    msg = (f"no deceleration time makes the catch feasible (t_c = {spec.catch.time:g} s, t_d scanned over "
           f"(0, {t_ws:.4g}] s); the least violation is at t_d = {best.t_d:.4g} s: {best.worst.detail} "
           f"(ratio {best.worst.ratio:.3f})")
    unreachable = [e.t_d for e in evals if e.ctrl is None]
    if unreachable and best.ctrl is not None:
        msg += f"; from t_d = {min(unreachable):.4g} s on the final point is out of reach"
    return msg


def _result(spec, pose, ev: _Eval, active: str) -> CatchResult:
    return CatchResult(spec, pose, ev.t_d, ev.knots, ev.ctrl, ev.q_f, ev.p_f, active, ev.checks)
