"""Exact mode: the parameter-domain NLPs (CasADi/IPOPT), built once per size and reused.

Unknowns are the control points x of alpha / alpha_ref (a clamped uniform cubic B-spline in w
on N spans, all positive: the end ramps of exact_path.py give rest at both ends whatever
alpha is there); beta = alpha'/2 and gamma = beta' (METHOD.md erratum 4: no extra 1/2) are
linear in x.

``hull``: every span is cut into m equal sub-intervals s. With A_s >= the Bezier points of
alpha on s, B_s >= |those of beta|, G_s >= |those of gamma| (auxiliary bound variables,
METHOD.md erratum 6 applied per sub-interval), per sub-interval and axis
    P2 A + P1 B <= a_lim,   sqrt(A) (P3 A + 3 P2 B + P1 G) <= j_lim,
where P1..P3 bound |s~'|, |s~''|, |s~'''| on s. Velocity (per axis) and feed are rows on
the degree-4 Bezier points of l(w) alpha(w) <= v^2 (F^2), l a linear upper bound of s~_i'^2
(|s~'|^2) on s (exact._Problem._square_bounds): the path's speed is taken where alpha is, not
at its maximum over s (same spans: star 1.117 -> 1.067 of the v+a bound, butterfly 1.083 -> 1.028).
``grid``: the exact nonlinear constraints only at the N + 1 knots (the STOTG baseline).
Everything that depends on the path or the limits is a parameter.
"""

from __future__ import annotations

from functools import lru_cache

import casadi as ca
import numpy as np
import scipy.sparse as sp

from gcodetraj.geometry.bezier import restrict
from gcodetraj.spline.bspline import (
    basis_matrix,
    bezier_pieces,
    clamped_knots,
    derivative_operator,
)

GAUSS = 6  # Gauss-Legendre points per span of the objective's quadrature
X_MIN = 1e-8  # control points of alpha / alpha_ref (and A) stay above this


def operators(n_spans: int):
    """alpha, beta, gamma control-point maps (each from the N + 3 alpha points)."""
    knots = clamped_knots(3, n_spans + 3)
    return knots, 0.5 * derivative_operator(knots, 3, 1), 0.5 * derivative_operator(knots, 3, 2)


@lru_cache(maxsize=64)
def quadrature(n_spans: int) -> tuple[np.ndarray, np.ndarray]:
    """(Q, weights) with T ~ sum weights / sqrt(Q @ alpha): Gauss per span, and on the first and
    last spans in z with w = h z^2 (resp. 1 - h z^2), which also stays accurate where alpha is
    small at the ends."""
    h = 1.0 / n_spans
    xg, wg = np.polynomial.legendre.leggauss(GAUSS)
    xg, wg = 0.5 * (xg + 1.0), 0.5 * wg
    pts, wts = [], []
    for k in range(n_spans):
        if k == 0 or k == n_spans - 1:
            z = xg  # w - edge = h z^2, dw = 2 h z dz
            w = h * z**2 if k == 0 else 1.0 - h * z**2
            pts.append(w), wts.append(2.0 * h * z * wg)
        else:
            pts.append(k * h + h * xg), wts.append(h * wg)
    w = np.clip(np.concatenate(pts), 0.0, 1.0)
    return basis_matrix(clamped_knots(3, n_spans + 3), 3, w), np.concatenate(wts)


def _objective(x, n_spans):
    q, wts = quadrature(n_spans)
    return ca.dot(ca.DM(wts), 1.0 / ca.sqrt(ca.mtimes(ca.sparsify(ca.DM(q)), x)))


# The start is feasible and close (exact._Problem.guess, certified): a small initial barrier
# and bound push keep IPOPT near it instead of pushing into the interior first (several times
# fewer iterations). tol: certify guarantees the limits; 1e-5 takes a fifth fewer iterations
# than 1e-6 and leaves T at most 0.1 % above (tut, pocket, star, butterfly: 0.02-0.07 %).
_OPTS = {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes", "ipopt.max_iter": 600,
         "ipopt.tol": 1e-5, "ipopt.acceptable_tol": 1e-4,
         "ipopt.mu_init": 1e-4, "ipopt.bound_push": 1e-6, "ipopt.bound_frac": 1e-6,
         "ipopt.bound_relax_factor": 0.0}  # sqrt(A) needs A > 0 at every iterate


@lru_cache(maxsize=32)
def sub_operators(n_spans: int, m: int) -> tuple[sp.csr_matrix, sp.csr_matrix, sp.csr_matrix]:
    """Bezier control points of alpha, beta, gamma on each of the S = N m equal sub-intervals
    of the N spans (m per span), as sparse maps of the N + 3 alpha points: (4 S, N + 3),
    (3 S, N + 3), (2 S, N + 3), rows sub-interval-major. Each sub-interval's points bound the
    state there (convex hull), much tighter than the span's B-spline points."""
    knots, db, dg = operators(n_spans)
    n = n_spans + 3
    out = []
    for deg, ctrl, kn in ((3, np.eye(n), knots), (2, db, knots[1:-1]), (1, dg, knots[2:-2])):
        pieces = bezier_pieces(ctrl, kn, deg)  # (N, deg + 1, n)
        eye = np.eye(deg + 1)
        cuts = [restrict(eye, q / m, (q + 1) / m) for q in range(m)]  # Bernstein restriction
        sub = np.einsum("qij,kjc->kqic", np.array(cuts), pieces).reshape(n_spans * m * (deg + 1), n)
        sub[np.abs(sub) < 1e-15 * np.abs(sub).max()] = 0.0
        out.append(sp.csr_matrix(sub))
    return tuple(out)


@lru_cache(maxsize=32)
def hull_solver(n_spans: int, m: int, n_axes: int, speed_rows: bool = True, axis_rows: bool = True):
    """(solver, n_x, n_g) for N spans with m constraint sub-intervals each and n_axes moving
    axes. x = [alpha points (N+3), A (S), B / N (S), G / N^2 (S)] with S = N m; p = 7 n_axes S
    coefficients ordered (pa2, pa1, pj3, pj2, pj1, lv0, lv1) x axis x sub-interval (the B and
    G ones already multiplied by N and N^2), then the feed's (lf0, lf1) x sub-interval. The
    first 14 S rows of g are linear (A, B, G above the Bezier points), then per axis the
    acceleration and jerk rows, then with ``speed_rows`` the feed rows and with ``axis_rows``
    the velocity rows (without them the caller bounds A by the feed and velocity instead)."""
    N, S, na = n_spans, n_spans * m, n_axes
    n = N + 3
    ea, eb, eg = sub_operators(N, m)
    eb, eg = eb / N, eg / N**2  # B and G in units of N and N^2: every variable is O(alpha)
    rep = [sp.kron(sp.identity(S), np.ones((k, 1))) for k in (4, 3, 2)]  # each sub-interval's aux
    z = sp.csr_matrix((S * 4, S))
    lin = sp.vstack([
        sp.hstack([ea, -rep[0], z[:4 * S], z[:4 * S]]),
        sp.hstack([eb, z[:3 * S], -rep[1], z[:3 * S]]),
        sp.hstack([-eb, z[:3 * S], -rep[1], z[:3 * S]]),
        sp.hstack([eg, z[:2 * S], z[:2 * S], -rep[2]]),
        sp.hstack([-eg, z[:2 * S], z[:2 * S], -rep[2]]),
    ]).tocsc()
    x = ca.SX.sym("x", n + 3 * S)
    xa, A, B, G = x[:n], x[n:n + S], x[n + S:n + 2 * S], x[n + 2 * S:]
    p = ca.SX.sym("p", 7 * na * S + 2 * S)
    c = [[p[(i * na + a) * S:(i * na + a + 1) * S] for a in range(na)] for i in range(7)]
    g = [ca.mtimes(ca.DM(lin), x)]
    sa = ca.sqrt(A)
    for a in range(na):
        g.append(c[0][a] * A + c[1][a] * B - 1.0)
        g.append(sa * (c[2][a] * A + c[3][a] * B + c[4][a] * G) - 1.0)
    # velocity per axis, then feed: the Bezier points of (l0 (1 - t) + l1 t) alpha, degree 4
    bez = [ca.mtimes(ca.DM(sp.csc_matrix(ea[k::4])), xa) for k in range(4)]
    feed = 7 * na * S
    ends = [(c[5][a], c[6][a]) for a in range(na)] if axis_rows else []
    for l0, l1 in ends + [(p[feed:feed + S], p[feed + S:])] if speed_rows else []:
        g += [l0 * bez[0] - 1.0, (3.0 * l0 * bez[1] + l1 * bez[0]) / 4.0 - 1.0,
              (l0 * bez[2] + l1 * bez[1]) / 2.0 - 1.0, (l0 * bez[3] + 3.0 * l1 * bez[2]) / 4.0 - 1.0,
              l1 * bez[3] - 1.0]
    g = ca.vertcat(*g)
    nlp = {"x": x, "p": p, "f": _objective(xa, N), "g": g}
    return ca.nlpsol(f"exact_hull_{N}_{m}_{na}_{int(speed_rows)}{int(axis_rows)}", "ipopt", nlp, _OPTS), x.numel(), g.numel()


def grid_points(n_spans: int) -> np.ndarray:
    """The grid of the STOTG baseline: the N + 1 knots, ends included."""
    return np.arange(n_spans + 1) / n_spans


@lru_cache(maxsize=32)
def grid_solver(n_spans: int):
    """(solver, n_x, n_g): x = alpha points; p = per knot pv (3), pf, pa2, pa1, pj3, pj2, pj1."""
    N = n_spans
    n = N + 3
    knots, db, dg = operators(N)
    wk = grid_points(N)
    ba = basis_matrix(knots, 3, wk)
    bb = basis_matrix(knots[1:-1], 2, wk) @ db
    bg = basis_matrix(knots[2:-2], 1, wk) @ dg
    xa = ca.SX.sym("xa", n)
    p = ca.SX.sym("p", 19 * (N + 1))
    al, be, ga = (ca.mtimes(ca.sparsify(ca.DM(m)), xa) for m in (ba, bb, bg))
    g = []
    for k in range(N + 1):
        c = p[19 * k:19 * (k + 1)]
        for ax in range(3):
            g.append(c[ax] * al[k])
            g.append(c[4 + ax] * al[k] + c[7 + ax] * be[k])
            g.append(ca.sqrt(al[k]) * (c[10 + ax] * al[k] + c[13 + ax] * be[k] + c[16 + ax] * ga[k]))
        g.append(c[3] * al[k])
    nlp = {"x": xa, "p": p, "f": _objective(xa, N), "g": ca.vertcat(*g)}
    return ca.nlpsol(f"exact_grid_{N}", "ipopt", nlp, _OPTS), n, len(g)


def grid_bounds(n_spans: int) -> tuple[np.ndarray, np.ndarray]:
    """lbg, ubg of the grid NLP: velocity and feed <= 1, |acceleration|, |jerk| <= 1."""
    lo = np.tile([-np.inf, -1, -1] * 3 + [-np.inf], n_spans + 1)
    return lo, np.ones_like(lo)
