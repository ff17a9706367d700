"""The polish (plan/polish.py): one NLP over a run's points and durations, taken only where its
stitched plan passes the exact check and is faster."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from gcodetraj.config import MachineConfig, PlannerOptions
from gcodetraj.emit.sample import sample
from gcodetraj.errors import InfeasibleError, SourceSpot
from gcodetraj.geometry.base import PathControl, Program
from gcodetraj.geometry.line import Line
from gcodetraj.plan import coupled, polish, window
from gcodetraj.plan.coupled import plan_coupled
from gcodetraj.plan.pieces import build_pieces
from gcodetraj.plan.window import ChordSpline
from gcodetraj.spline.bspline import basis_matrix, clamped_knots, derivative_control_points, derivative_operator

V, A, J = 80.0, 500.0, 10000.0
SQUARE = [[0, 0, 0], [40, 0, 0], [40, 30, 0], [0, 30, 0], [0, 0, 0]]


def square(tol: float = 0.2):
    pts = np.asarray(SQUARE, dtype=float)
    segs = [Line(pts[i], pts[i + 1], i + 2, 99999.0, PathControl()) for i in range(len(pts) - 1)]
    return Program("square.nc", pts[0], segs), segs, MachineConfig(planner=PlannerOptions(tolerance=tol))


def dense_ok(res, segs, tol) -> bool:
    """Limits, tolerance and rest at both ends on a table sampled at 0.5 ms."""
    tab = sample(res.trajectory, 0.0005)
    slack = 1 + 1e-9
    limits = all(np.all(np.abs(c) <= lim * slack) for c, lim in ((tab.v, V), (tab.a, A), (tab.j, J)))
    inside = np.min(np.stack([s.distance(tab.p) for s in segs]), axis=0).max() <= tol + 1e-9
    rest = all(np.all(tab.v[e] == 0) and np.all(np.abs(tab.a[e]) < 1e-9) for e in (0, -1))
    return bool(limits and inside and rest)


def test_refining_keeps_the_curve():
    rng = np.random.default_rng(3)
    plan = ChordSpline(rng.normal(size=(9, 3)), 0.7)
    u = np.linspace(0.0, 1.0, 401)
    for factor in (2, 3):
        fine = polish.refined(plan, factor)
        assert len(fine.ctrl) == factor * 6 + 3 and fine.duration == plan.duration
        here = basis_matrix(clamped_knots(3, 9), 3, u) @ plan.ctrl
        there = basis_matrix(clamped_knots(3, len(fine.ctrl)), 3, u) @ fine.ctrl
        assert np.max(np.abs(here - there)) < 1e-12


def test_refine_factor_follows_the_budget():
    ns = (10, 10)  # 20 / 34 / 48 points refined by 1 / 2 / 3
    per_s = polish.POINTS_PER_S
    assert polish.refine_factor(ns, 48 / per_s) == 3
    assert polish.refine_factor(ns, 47 / per_s) == 2
    assert polish.refine_factor(ns, 33 / per_s) == 1
    assert polish.refine_factor(ns, 19 / per_s) == 0
    assert polish.refine_factor((10,) * 1000, 1e6) == 0  # past MOST_POINTS


def test_polish_is_faster_and_keeps_every_guarantee(monkeypatch):
    program, segs, config = square()
    polished = plan_coupled(program, config)
    assert polished.stats.nlp_solves >= 1 and dense_ok(polished, segs, 0.2)
    monkeypatch.setattr(polish, "refine_factor", lambda ns, reference_time: 0)
    alone = plan_coupled(program, config)
    assert polished.trajectory.duration < 0.996 * alone.trajectory.duration  # 2.239 against 2.250 s


@pytest.mark.parametrize("spoil", ["faster", "outside"])
def test_a_proposal_that_breaks_a_guarantee_is_not_taken(monkeypatch, spoil):
    """Whatever IPOPT proposes, only a stitched plan that passes the exact check is kept: here
    the proposal is spoilt (10 % faster on the same curve: past the limits it touches; or one
    point moved 0.3 mm out of its tube), and the run is planned by the rolling horizon's own
    search, as where IPOPT fails, bytes and all."""
    program, segs, config = square()
    real = polish.polished
    proposals = []

    def spoilt(pieces, plan, *args):
        out = real(pieces, plan, *args)
        proposals.append(sum(s.duration for s in out))
        if spoil == "faster":
            return [ChordSpline(s.ctrl, 0.9 * s.duration) for s in out]
        k = len(out) // 2
        moved = out[k].ctrl.copy()
        moved[len(moved) // 2] += [0.0, 0.3, 0.0]
        return out[:k] + [ChordSpline(moved, out[k].duration)] + out[k + 1:]

    monkeypatch.setattr(polish, "polished", spoilt)
    kept = plan_coupled(program, config)
    assert proposals and dense_ok(kept, segs, 0.2)
    monkeypatch.setattr(polish, "polished", lambda *args: None)
    unpolished = plan_coupled(program, config)
    assert kept.trajectory.duration == unpolished.trajectory.duration > min(proposals)
    assert all(np.array_equal(p.ctrl, q.ctrl) for p, q in zip(kept.trajectory.pieces, unpolished.trajectory.pieces))


def test_the_stitched_plan_ends_exactly_at_rest_on_the_end_point(monkeypatch):
    """IPOPT holds the end only to its tolerances: the stitch puts the last three points on the
    programmed end (here the proposal ends 1e-4 mm off it, well inside the tube)."""
    program, segs, config = square()
    real = polish.polished

    def off(pieces, plan, *args):
        out = real(pieces, plan, *args)
        moved = out[-1].ctrl.copy()
        moved[-3:] += [1e-4, 0.0, 0.0]
        return out[:-1] + [ChordSpline(moved, out[-1].duration)]

    monkeypatch.setattr(polish, "polished", off)
    res = plan_coupled(program, config)
    assert res.stats.nlp_solves >= 1 and dense_ok(res, segs, 0.2)
    assert np.array_equal(res.trajectory.pieces[-1].ctrl[-3:], np.tile(segs[-1].end, (3, 1)))


def test_rest_is_exact_where_the_last_points_are_equal():
    """Derivative control points by differences: equal points give exactly 0, where the
    operator's rounded rows leave a residue (the dense check's rest limit is 1e-9)."""
    n = 27
    ctrl = np.zeros((n, 3))
    ctrl[:, 1] = np.linspace(0.0, 120.0, n) ** 1.1
    ctrl[-3:] = ctrl[-1]
    knots = clamped_knots(3, n)
    for r in (1, 2, 3):
        assert r == 3 or np.all(derivative_control_points(ctrl, knots, 3, r)[-1] == 0.0)  # velocity, acceleration
        assert np.allclose(derivative_control_points(ctrl, knots, 3, r), derivative_operator(knots, 3, r) @ ctrl,
                           rtol=1e-12, atol=1e-9)
    assert np.any(derivative_operator(knots, 3, 2)[-1] @ ctrl != 0.0)


def test_a_planar_tubes_lean_rows_imply_the_other_three():
    """The polish keeps two of a planar tube's five rows per point: wherever the two hold (and
    the pinned coordinate is the piece's), so do all five; a tube out of the plane keeps all."""
    program, _, config = square()
    pieces = build_pieces(program, config.planner)
    frames = window.frames(pieces)
    ns = tuple(9 for _ in pieces)
    rows = window.WindowRows(ns, (False,) * len(pieces), window.region_counts(pieces, ns))
    rng = np.random.default_rng(5)
    for k, p in enumerate(pieces):
        full, lean = (rows.shape_rows(pieces, k, program.start, frames[k], lean=v) for v in (False, True))
        assert len(lean[2]) == 2 * ns[k] and len(full[2]) == 5 * ns[k]
        d, m1, _ = frames[k]
        lo, hi = lean[2].reshape(-1, 2), lean[3].reshape(-1, 2)
        for _ in range(200):  # points anywhere in the lean rows' box, z on the plane
            along, side = rng.uniform(lo, hi).T
            q = np.outer(along, d) + np.outer(side, m1)
            q[:, 2] = p.a[2] - program.start[2]
            value = np.einsum("ikx,ix->ik", full[0].reshape(ns[k], 5, 3), q)
            assert np.all(value >= full[2].reshape(-1, 5) - 1e-12) and np.all(value <= full[3].reshape(-1, 5) + 1e-12)
    tilted = replace(pieces[0], flat=(False, False, False))
    assert len(rows.shape_rows([tilted] + pieces[1:], 0, program.start, frames[0], lean=True)[2]) == 5 * ns[0]


def test_an_unsearched_start_that_corners_itself_falls_back_to_the_search(monkeypatch):
    """The polish's start (the rolling horizon without its search) may fail its committed-piece
    check where the searched windows would not: the run is then planned by the search alone."""
    program, segs, config = square()
    real = coupled._rolling_horizon

    def cornered(run, hz, progress, give_up=None, budget=None, search=True):
        if not search:
            raise InfeasibleError("cornered", SourceSpot(run.file, 2))
        return real(run, hz, progress, give_up, budget)

    monkeypatch.setattr(coupled, "_rolling_horizon", cornered)
    res = plan_coupled(program, config)
    assert res.stats.nlp_solves == 0 and dense_ok(res, segs, 0.2)
    monkeypatch.setattr(polish, "refine_factor", lambda ns, reference_time: 0)
    assert plan_coupled(program, config).trajectory.duration == res.trajectory.duration


def test_an_iterate_at_the_iteration_limit_is_still_a_proposal(monkeypatch):
    """Where IPOPT stops at its iteration limit, its iterate goes to the stitch and the check like
    any other proposal, instead of being thrown away for the full search."""
    program, segs, config = square()
    full = plan_coupled(program, config)
    monkeypatch.setitem(polish._OPTS, "ipopt.max_iter", 30)
    statuses = []
    real = polish.ca.nlpsol

    def spied(*args, **kw):
        solver = real(*args, **kw)

        def solve(**inputs):
            out = solver(**inputs)
            statuses.append(solver.stats()["return_status"])
            return out
        solve.stats = solver.stats
        return solve

    monkeypatch.setattr(polish.ca, "nlpsol", spied)
    cut = plan_coupled(program, config)
    monkeypatch.setattr(polish, "polished", lambda *args: None)
    unpolished = plan_coupled(program, config)
    assert statuses == ["Maximum_Iterations_Exceeded"] and dense_ok(cut, segs, 0.2)
    assert full.trajectory.duration <= cut.trajectory.duration < unpolished.trajectory.duration
