"""Exact mode: the parameter-domain NLPs (CasADi/IPOPT), built once per span count and reused.

Unknowns are the control points x of alpha / alpha_ref (a clamped uniform cubic B-spline in w
on N spans, x_0 = x_N+2 = 0 for rest at both ends, see exact_path.py); beta = alpha'/2 and
gamma = beta' (METHOD.md erratum 4: no extra 1/2) are linear in x.

``hull``: per span k and axis, with A_k >= the alpha points acting on span k, B_k >= |beta
points|, G_k >= |gamma points| (auxiliary bound variables, METHOD.md erratum 6),
    P2 A + P1 B <= a_lim,   sqrt(A) (P3 A + 3 P2 B + P1 G) <= j_lim,
where P1..P3 bound |s~'|, |s~''|, |s~'''| on the span; velocity and feed are upper bounds on x.
``grid``: the exact nonlinear constraints only at the N - 1 inner knots (the STOTG baseline).
Everything that depends on the path or the limits is a parameter.
"""

from __future__ import annotations

from functools import lru_cache

import casadi as ca
import numpy as np

from gcodetraj.spline.bspline import basis_matrix, clamped_knots, derivative_operator

GAUSS = 6  # Gauss-Legendre points per span of the objective's quadrature
X_MIN = 1e-8  # inner control points of alpha / alpha_ref stay above this


def operators(n_spans: int):
    """alpha, beta, gamma control-point maps (each from the N + 3 alpha points)."""
    knots = clamped_knots(3, n_spans + 3)
    return knots, 0.5 * derivative_operator(knots, 3, 1), 0.5 * derivative_operator(knots, 3, 2)


@lru_cache(maxsize=64)
def quadrature(n_spans: int) -> tuple[np.ndarray, np.ndarray]:
    """(Q, weights) with T ~ sum weights / sqrt(Q @ alpha): Gauss per span, and on the first and
    last spans in z with w = h z^2 (resp. 1 - h z^2), where alpha ~ w makes the integrand smooth."""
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
    return ca.dot(ca.DM(wts), 1.0 / ca.sqrt(ca.mtimes(ca.DM(q), x)))


_OPTS = {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes", "ipopt.max_iter": 600,
         "ipopt.tol": 1e-9, "ipopt.acceptable_tol": 1e-6,
         "ipopt.bound_relax_factor": 0.0}  # sqrt(A) needs A > 0 at every iterate


@lru_cache(maxsize=32)
def hull_solver(n_spans: int):
    """(solver, n_x, n_g): x = [alpha points (N+3), A (N), B (N), G (N)], p = 15 N coefficients."""
    N = n_spans
    n = N + 3
    _, db, dg = operators(N)
    xa = ca.SX.sym("xa", n)
    A, B, G = (ca.SX.sym(s, N) for s in "ABG")
    p = ca.SX.sym("p", 15 * N)  # per span: pa2 (3), pa1 (3), pj3 (3), pj2 (3), pj1 (3)
    cb, cg = ca.mtimes(ca.DM(db), xa), ca.mtimes(ca.DM(dg), xa)
    g = []
    for k in range(N):
        g += [xa[k + i] - A[k] for i in range(4)]
        g += [s * cb[k + i] - B[k] for i in range(3) for s in (1, -1)]
        g += [s * cg[k + i] - G[k] for i in range(2) for s in (1, -1)]
        c = p[15 * k:15 * (k + 1)]
        for ax in range(3):
            g.append(c[ax] * A[k] + c[3 + ax] * B[k] - 1.0)
            g.append(ca.sqrt(A[k]) * (c[6 + ax] * A[k] + c[9 + ax] * B[k] + c[12 + ax] * G[k]) - 1.0)
    x = ca.vertcat(xa, A, B, G)
    nlp = {"x": x, "p": p, "f": _objective(xa, N), "g": ca.vertcat(*g)}
    return ca.nlpsol(f"exact_hull_{N}", "ipopt", nlp, _OPTS), x.numel(), len(g)


@lru_cache(maxsize=32)
def grid_solver(n_spans: int):
    """(solver, n_x, n_g): x = alpha points; p = per inner knot pv (3), pf, pa2, pa1, pj3, pj2, pj1."""
    N = n_spans
    n = N + 3
    knots, db, dg = operators(N)
    wk = np.arange(1, N) / N
    ba = basis_matrix(knots, 3, wk)
    bb = basis_matrix(knots[1:-1], 2, wk) @ db
    bg = basis_matrix(knots[2:-2], 1, wk) @ dg
    xa = ca.SX.sym("xa", n)
    p = ca.SX.sym("p", 19 * (N - 1))
    al, be, ga = (ca.mtimes(ca.DM(m), xa) for m in (ba, bb, bg))
    g = []
    for k in range(N - 1):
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
    lo = np.tile([-np.inf, -1, -1] * 3 + [-np.inf], n_spans - 1)
    return lo, np.ones_like(lo)
