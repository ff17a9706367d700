"""The coupled planner on small programs built in code: limits, tolerance, rest, fallbacks."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from gcodetraj.config import MachineConfig, PlannerOptions
from gcodetraj.emit.sample import sample
from gcodetraj.gcode.interpret import interpret
from gcodetraj.gcode.load import load_program
from gcodetraj.gcode.parse import parse_program
from gcodetraj.geometry.base import Dwell, PathControl, PathMode, Program
from gcodetraj.geometry.line import Line
from gcodetraj.plan import coupled, window
from gcodetraj.plan.coupled import _exact_ok, plan_coupled, rest_to_rest
from gcodetraj.plan.pieces import ArcPiece, TubeChord, build_pieces
from gcodetraj.plan.window import ChordSpline, operators

V, A, J = 80.0, 500.0, 10000.0


def polyline(points, feed=100.0, control=PathControl()):
    pts = np.asarray(points, dtype=float)
    return [Line(pts[i], pts[i + 1], i + 2, feed, control) for i in range(len(pts) - 1)]


def check(program, segs, tol, config):
    res = plan_coupled(program, config)
    tab = sample(res.trajectory, 0.0005)
    slack = 1 + 1e-9
    assert np.all(np.abs(tab.v) <= V * slack)
    assert np.all(np.abs(tab.a) <= A * slack)
    assert np.all(np.abs(tab.j) <= J * slack)
    dist = np.min(np.stack([s.distance(tab.p) for s in segs]), axis=0)
    assert dist.max() <= tol + 1e-9
    assert np.allclose(tab.p[0], segs[0].start, atol=1e-9)
    assert np.allclose(tab.p[-1], segs[-1].end, atol=1e-9)
    for end in (0, -1):
        assert np.all(np.abs(tab.v[end]) < 1e-9) and np.all(np.abs(tab.a[end]) < 1e-9)
    return res, tab


ZIGZAG = [[0, 0, 0], [10, 0, 0], [10, 10, 0], [20, 10, 0], [20, 0, 0], [40, 0, 0], [40, 30, 5]]


@pytest.mark.parametrize("tol", [0.2, 0.01, 0.001])
def test_corners_hold_limits_and_tolerance(tol):
    segs = polyline(ZIGZAG)
    config = MachineConfig(planner=PlannerOptions(tolerance=tol))
    res, _ = check(Program("z.nc", segs[0].start, segs), segs, tol, config)
    assert res.stats.fallbacks == []  # every window found an LP solution


# Blending inside the tolerance must never lose to stopping at every corner (G61.1), and where the
# tolerance leaves room it must gain. At 0.001 mm the chord formulation lost (issue 16: 2.442 s
# against 2.397 s); polished it is 2.291 s, 4.3 % faster: a 90-degree corner within 1 um allows
# well under 1 mm/s, so the corners stop nearly as much as at an exact stop.
@pytest.mark.parametrize("tol, share", [(0.2, 0.95), (0.01, 0.95), (0.001, 0.99)])
def test_blending_beats_stopping_at_every_corner(tol, share):
    config = MachineConfig(planner=PlannerOptions(tolerance=tol))
    segs = polyline(ZIGZAG)
    stops = polyline(ZIGZAG, control=PathControl(mode=PathMode.EXACT_STOP))
    blended = plan_coupled(Program("z.nc", segs[0].start, segs), config).trajectory.duration
    stopped = plan_coupled(Program("z.nc", stops[0].start, stops), config).trajectory.duration
    assert blended < share * stopped


def test_looser_tolerance_is_faster():
    segs = polyline(ZIGZAG)
    times = [plan_coupled(Program("z.nc", segs[0].start, segs),
                          MachineConfig(planner=PlannerOptions(tolerance=t))).trajectory.duration
             for t in (0.2, 0.001)]
    assert times[0] < times[1]


def test_feed_caps_path_speed():
    segs = polyline([[0, 0, 0], [30, 0, 0], [30, 20, 0]], feed=20.0)
    res, tab = check(Program("f.nc", segs[0].start, segs), segs, 0.2, MachineConfig())
    assert np.linalg.norm(tab.v, axis=1).max() <= 20.0 * (1 + 1e-9)
    assert np.linalg.norm(tab.v, axis=1).max() > 19.0


def test_exact_stop_mode_stops_at_every_block_end():
    segs = polyline([[0, 0, 0], [10, 0, 0], [20, 0, 0]], control=PathControl(PathMode.EXACT_STOP))
    res, _ = check(Program("s.nc", segs[0].start, segs), segs, 0.2, MachineConfig())
    p, v, a, _ = res.trajectory.at(res.trajectory.breaks)
    at_mid = np.linalg.norm(p - [10.0, 0.0, 0.0], axis=1) < 1e-9  # the block end, between pieces
    assert at_mid.any()
    v, a = v[at_mid], a[at_mid]
    assert np.abs(v).max() < 1e-9 and np.abs(a).max() < 1e-9


def test_dwell_is_held_at_rest():
    segs = polyline([[0, 0, 0], [10, 0, 0], [20, 0, 0]])
    prog = Program("d.nc", segs[0].start, [segs[0], Dwell(3, 0.5), segs[1]])
    res = plan_coupled(prog, MachineConfig())
    held = [p for p in res.trajectory.pieces if np.ptp(p.ctrl, axis=0).max() == 0]
    assert len(held) == 1 and held[0].duration == 0.5


def test_fallback_when_every_solve_fails(monkeypatch, rolling_horizon_only):
    """With no QP ever succeeding, the safe plan (stop at every chord end) still meets everything."""

    class Failing:
        def solve(self, *args, **kwargs):
            return None

        def step(self, *args, **kwargs):  # the sequential LP's step fails too
            return None

    monkeypatch.setattr(coupled, "window_lp", lambda ns, feeds, regions=None, timed=False: Failing())
    monkeypatch.setattr(coupled.ExactRun, "faster_than", lambda self, time: None)  # the safe plan is kept
    segs = polyline(ZIGZAG)
    res, _ = check(Program("z.nc", segs[0].start, segs), segs, 0.2, MachineConfig())
    # the plan stops at every piece end (rest to rest along each chord)
    assert len(res.trajectory.pieces) == res.stats.pieces
    assert all(np.allclose(p.ctrl[-1], p.ctrl[-2]) and np.allclose(p.ctrl[-2], p.ctrl[-3]) for p in res.trajectory.pieces)
    # every window that took new pieces falls back; one that holds only the committed tail has
    # nothing new to fit and keeps it without a report
    assert 0 < len(res.stats.fallbacks) < res.stats.windows


def test_tightening_shortens_and_keeps_limits(monkeypatch, rolling_horizon_only):
    """Shortening piece 1 after the first feasible rung beats the rung, within every limit (the
    plain duration search, without the sequential LP that replaces it on short runs)."""
    monkeypatch.setattr(coupled, "STEP_MAX_PIECES", 0)
    segs = polyline(ZIGZAG)
    prog = Program("z.nc", segs[0].start, segs)
    config = MachineConfig(planner=PlannerOptions(tolerance=0.2))
    tight, _ = check(prog, segs, 0.2, config)
    monkeypatch.setattr(coupled._Tightener, "__call__", lambda self, sol, attempt: sol)
    plain = plan_coupled(prog, config)
    assert tight.trajectory.duration < 0.97 * plain.trajectory.duration
    assert tight.stats.lp_solves > plain.stats.lp_solves


def test_tightener_keeps_only_what_the_lp_accepted():
    base = [ChordSpline(np.zeros((6, 3)), 1.0), ChordSpline(np.zeros((6, 3)), 2.0)]
    asked = []

    def attempt(t):  # feasible while piece 1 keeps at least 1.5 s
        asked.append(t.copy())
        return [ChordSpline(np.zeros((6, 3)), float(x)) for x in t] if t[1] >= 1.5 else None

    tighten = coupled._Tightener()
    out = tighten(base, attempt)
    assert 1.5 <= out[1].duration < 2.0 and out[0].duration == 1.0
    assert len(asked) <= coupled.TIGHTEN_TRIES and all(t[0] == 1.0 for t in asked)
    assert tighten(base, lambda t: None) is base  # nothing feasible: the rung's own plan
    asked.clear()
    tighten(base, lambda t: asked.append(t) or None)  # after a failed window, one probe only
    assert len(asked) == 1


def test_exact_check_rejects_violations():
    lim = MachineConfig().limits.to_limits()
    piece = TubeChord(np.zeros(3), np.array([10.0, 0, 0]), 0.1, np.inf, False, [(0.0, 1)])
    n = 8
    good = rest_to_rest(piece, n, lim)
    assert _exact_ok(good, piece, lim)
    fast = ChordSpline(good.ctrl, good.duration * 0.99)  # every limit scales with T^-r
    assert not _exact_ok(fast, piece, lim)
    shifted = ChordSpline(good.ctrl + np.array([0, 0.11, 0]), good.duration)
    assert not _exact_ok(shifted, piece, lim)
    fed = TubeChord(piece.a, piece.b, 0.1, 10.0, False, [(0.0, 1)])
    assert not _exact_ok(good, fed, lim)


def test_exact_check_holds_the_tubes_capsule():
    """A control point may lie past a chord's end by a solver's 1e-8 mm (within the radius of
    the end point, so within the tolerance), not past the capsule round the chord."""
    lim = MachineConfig().limits.to_limits()
    piece = TubeChord(np.zeros(3), np.array([10.0, 0, 0]), 0.1, np.inf, False, [(0.0, 1)])
    good = rest_to_rest(piece, 8, lim)

    def moved(j, offset):
        ctrl = good.ctrl.copy()
        ctrl[j] += offset
        return ChordSpline(ctrl, good.duration * 10)  # slow: only the tube can fail

    assert _exact_ok(moved(0, [-3e-8, 0.05, 0]), piece, lim)  # behind the start by HiGHS's tolerance
    assert _exact_ok(moved(-1, [0.06, 0.079, 0]), piece, lim)  # past the end, 0.0988 mm from it
    assert not _exact_ok(moved(-1, [0.06, 0.081, 0]), piece, lim)  # 0.1008 mm from the end
    assert not _exact_ok(moved(0, [-0.101, 0, 0]), piece, lim)


@pytest.mark.parametrize("n", [7, 10, 16, 40])
def test_limit_rows_hold_all_of_each_derivative_control_point(n):
    """The LP's limit rows list only points j .. j + r for the r-th derivative control point j:
    every entry of the operator outside that band is zero, so no term is dropped."""
    for r, (op, band) in enumerate(zip(operators(n), window.banded(n)), 1):
        rebuilt = np.zeros_like(op)
        for j in range(n - r):
            rebuilt[j, j:j + r + 1] = band[j]
        assert np.array_equal(rebuilt, op), r


def test_arc_reference_goes_round_in_the_axes_best_direction():
    """An arc piece's reference speed: the circle at the band's outer radius with the centripetal
    acceleration and jerk the axes allow in their best direction (45 deg to X and Y), so the guess
    is not below what the plans reach (the worst direction guessed 40 mm/s on the pocket's R3
    corners, where plans reach 48-57)."""
    program = load_program(str(Path(__file__).resolve().parents[1] / "samples" / "pocket.ngc"))
    config = MachineConfig(planner=PlannerOptions(tolerance=0.2))
    arc = next(p for p in build_pieces(program, config.planner) if isinstance(p, ArcPiece))
    lim = config.limits.to_limits()
    r = arc.arc.r_out
    v = coupled.path_caps(arc, lim)[0]
    assert v == pytest.approx(min(np.sqrt(r * A * np.sqrt(2)), (r * r * J * np.sqrt(2)) ** (1 / 3)), rel=1e-9)
    assert v > np.sqrt(r * A) * 1.1  # not the worst direction's


def test_rest_to_rest_is_tight():
    lim = MachineConfig().limits.to_limits()
    piece = TubeChord(np.zeros(3), np.array([10.0, 5.0, 0]), 0.1, np.inf, False, [(0.0, 1)])
    rr = rest_to_rest(piece, 8, lim)
    d1, d2, d3 = operators(8)
    ratios = [np.abs(d1 @ rr.ctrl).max() / (V * rr.duration),
              np.abs(d2 @ rr.ctrl).max() / (A * rr.duration ** 2),
              np.abs(d3 @ rr.ctrl).max() / (J * rr.duration ** 3)]
    assert max(ratios) == pytest.approx(1.0, rel=1e-6)


def test_tiny_collinear_moves_are_merged():
    xs = np.linspace(0, 10, 201)
    pts = np.stack([xs, 0.001 * np.sin(xs), np.zeros_like(xs)], axis=1)
    segs = polyline(pts)
    pieces = build_pieces(Program("m.nc", pts[0], segs), PlannerOptions(tolerance=0.01))
    assert len(pieces) == 4  # MAX_MERGED moves per piece at most
    assert all(p.radius > 0 for p in pieces)
    assert [m[1] for m in pieces[0].marks][:3] == [2, 3, 4]


def test_leading_dwell_is_held_at_the_start():
    segs = polyline([[0, 0, 0], [10, 0, 0]])
    res = plan_coupled(Program("d.nc", segs[0].start, [Dwell(1, 0.25), segs[0]]), MachineConfig())
    first = res.trajectory.pieces[0]
    assert first.duration == 0.25 and np.ptp(first.ctrl, axis=0).max() == 0
    assert res.trajectory.line_at(np.array([0.1]))[0] == 1


@pytest.mark.parametrize("radius,tol", [(3.0, 0.2), (1.0, 0.01), (10.0, 0.001)])
def test_arc_chord_region_lies_within_tolerance(radius, tol):
    """Every corner of an arc chord's widened region is within tol of the arc; beyond it is not.
    (Arcs become arc pieces where they can; chords remain for arcs in a turned plane, say.)"""
    from gcodetraj.geometry.arc import Arc
    from gcodetraj.plan.pieces import _chords

    arc = Arc.from_rotation([radius, 0, 0], [0, radius, 0], [0, 0, 0], "G17", 1, 2, 100.0, PathControl())
    pieces = _chords(arc, tol)
    assert len(pieces) > 1 and all(p.bulge is not None for p in pieces)
    lim = MachineConfig().limits.to_limits()
    for p in pieces:
        d = p.direction
        corners = [p.a + s * p.length * d + off for s in (0.0, 0.5, 1.0)
                   for off in (p.bulge * p.bulge_room, -p.bulge * p.radius)]
        assert arc.distance(np.array(corners)).max() <= tol * (1 + 1e-9)
        mid = 0.5 * (p.a + p.b)
        inside = ChordSpline(np.array([p.a, p.a, p.a, mid + 0.99 * p.bulge_room * p.bulge, p.b, p.b, p.b]), 1.0)
        outside = ChordSpline(np.array([p.a, p.a, p.a, mid + 1.01 * p.bulge_room * p.bulge, p.b, p.b, p.b]), 1.0)
        rel = outside.ctrl - p.a
        toward = (rel - np.outer(rel @ d, d)) @ p.bulge
        assert toward.max() > p.bulge_room
        assert not _exact_ok(ChordSpline(outside.ctrl, 1e3), p, lim)
        assert _exact_ok(ChordSpline(inside.ctrl, 1e3), p, lim)


def _line_marks_by_basis(pp, p):
    """The reference: B-spline basis evaluations on a grid, then bisection."""
    from gcodetraj.spline.bspline import basis_matrix, clamped_knots

    knots = clamped_knots(3, len(pp.ctrl))

    def along(tau):
        return (basis_matrix(knots, 3, tau) @ pp.ctrl - p.a) @ p.direction

    grid = np.linspace(0.0, 1.0, 257)
    on_grid = along(grid)
    dist = np.array([m[0] for m in p.marks[1:]])
    first = np.argmax(on_grid[None, :] >= dist[:, None], axis=1)
    hi = np.where(on_grid[first] >= dist, grid[first], 1.0)
    lo = grid[np.maximum(first - 1, 0)]
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        past = along(mid) >= dist
        hi, lo = np.where(past, mid, hi), np.where(past, lo, mid)
    return np.maximum.accumulate(hi)


@pytest.mark.parametrize("n", [7, 8, 12, 23, 40])
def test_line_marks_match_basis_bisection(n):
    rng = np.random.default_rng(n)
    for _ in range(20):
        length = rng.uniform(0.1, 20.0)
        a = rng.normal(size=3)
        d = rng.normal(size=3)
        d /= np.linalg.norm(d)
        lam = np.sort(rng.uniform(-0.02, 1.02, n))  # along the chord, a little beyond its ends
        ctrl = a + np.outer(lam * length, d) + rng.normal(scale=0.01, size=(n, 3))
        marks = [(0.0, 1)] + [(float(s), k + 2) for k, s in enumerate(np.sort(rng.uniform(0, length, 30)))]
        piece = TubeChord(a, a + length * d, 0.1, np.inf, False, marks)
        pp = ChordSpline(ctrl, 1.0)
        got = coupled._line_marks(pp, piece)
        assert got[0] == (0.0, 1) and [m[1] for m in got] == [m[1] for m in marks]
        assert np.allclose([m[0] for m in got[1:]], _line_marks_by_basis(pp, piece), rtol=0, atol=1e-12)


def test_feed_rows_left_out_are_checked(monkeypatch):
    """With every piece's feed rows left out, the exact check still holds the feed: solutions
    that exceed it are solved again with the rows."""
    segs = polyline([[0, 0, 0], [30, 0, 0], [30, 20, 0]], feed=20.0)
    prog = Program("f.nc", segs[0].start, segs)
    plain = plan_coupled(prog, MachineConfig())
    monkeypatch.setattr(coupled, "FEED_IDLE", 1e9)
    res, tab = check(prog, segs, 0.2, MachineConfig())
    assert np.linalg.norm(tab.v, axis=1).max() <= 20.0 * (1 + 1e-9)
    assert np.linalg.norm(tab.v, axis=1).max() > 19.0
    assert res.stats.lp_solves > plain.stats.lp_solves  # solved again with the rows
    assert res.trajectory.duration == pytest.approx(plain.trajectory.duration, rel=1e-6)


LINE_ARC_LINE = "G21 G90 G17\nG1 X50 Y0 F99999\nG3 X60 Y10 I0 J10\nG1 X60 Y50\nM2\n"


def line_arc_line():
    prog = interpret(parse_program(LINE_ARC_LINE, "lal.nc"), "lal.nc")
    return prog, [it for it in prog.items if hasattr(it, "at")]


def test_duration_step_keeps_only_confirmed_plans():
    """A step is a proposal: what the fixed-duration LP (attempt) rejects is never returned, a
    rejected proposal is tried at 0.3 and 0.1 of its change, steps repeat while they gain, and the
    result is never slower than its start."""
    base = [ChordSpline(np.zeros((7, 3)), 1.0), ChordSpline(np.zeros((7, 3)), 2.0)]
    returned = []

    def attempt_from(least):
        def attempt(t):  # feasible while the window keeps at least `least` of its time
            out = [ChordSpline(np.zeros((7, 3)), float(x)) for x in t] if t.sum() >= least * 3.0 - 1e-12 else None
            returned.append(out)
            return out
        return attempt

    def step(sol):  # proposes the whole trust region
        return 0.7 * np.array([s.duration for s in sol])

    assert coupled._duration_step(base, step, attempt_from(0.99), 6) is base  # 0.7, 0.91, 0.97 rejected
    out = coupled._duration_step(base, step, attempt_from(0.9), 1)  # one step: 0.7 rejected, 0.91 taken
    assert any(out is r for r in returned) and sum(s.duration for s in out) == pytest.approx(0.91 * 3.0)
    out = coupled._duration_step(base, step, attempt_from(0.8), 6)  # 0.91, 0.91, 0.97 of the last, then none
    assert any(out is r for r in returned) and sum(s.duration for s in out) == pytest.approx(0.91 ** 2 * 0.97 * 3.0)
    assert coupled._duration_step(base, lambda sol: 1.1 * np.array([1.0, 2.0]), attempt_from(0.0), 6) is base
    assert coupled._duration_step(base, lambda sol: None, attempt_from(0.0), 6) is base


def test_optimistic_steps_are_caught_by_the_exact_check(monkeypatch, rolling_horizon_only):
    """A step that proposes durations far too short (a broken linearisation) never reaches the
    table: its confirmation fails and the plan still holds every limit and the tolerance."""
    prog, segs = line_arc_line()
    config = MachineConfig(planner=PlannerOptions(tolerance=0.2))
    good = plan_coupled(prog, config)
    monkeypatch.setattr(window.WindowLP, "step",
                        lambda self, pieces, sol, *a, **k: 0.3 * np.array([s.duration for s in sol]))
    res, _ = check(prog, segs, 0.2, config)
    assert res.trajectory.duration > good.trajectory.duration


def test_timed_windows_are_never_slower_than_their_start(monkeypatch, rolling_horizon_only):
    """Every window's duration step returns a plan the fixed-duration LP and the exact check
    accepted (or its start), never longer than its start; and on the line-arc-line at 0.2 mm the
    plan beats the plain duration search (OMG-tools 1.546 s)."""
    prog, segs = line_arc_line()
    config = MachineConfig(planner=PlannerOptions(tolerance=0.2))
    real = coupled._duration_step
    seen = []

    def recorded(sol, step, attempt, tries):
        accepted = []
        out = real(sol, step, lambda t: accepted.append(attempt(t)) or accepted[-1], tries)
        seen.append((sol, out, accepted))
        return out

    monkeypatch.setattr(coupled, "_duration_step", recorded)
    res, _ = check(prog, segs, 0.2, config)
    assert seen and any(out is not sol for sol, out, _ in seen)
    for sol, out, accepted in seen:
        assert out is sol or any(out is a for a in accepted)
        assert sum(s.duration for s in out) <= sum(s.duration for s in sol)
    monkeypatch.setattr(coupled, "STEP_MAX_PIECES", 0)
    plain = plan_coupled(prog, config)
    assert res.trajectory.duration < 0.99 * plain.trajectory.duration  # with the arc as one piece: 1.654 / 1.699 s


def test_long_lines_are_three_pieces_with_the_lines_tube():
    """A line of at least LINE_SPLIT_MM is planned as LINE_PARTS equal chords (own durations,
    finer time grid at the blends), a shorter one as one; the parts keep the line's tube and
    source line, only the middle one keeps to the line, and the stop stays at the end."""
    segs = polyline([[0, 0, 0], [30, 0, 0], [30, 5, 0]])
    pieces = build_pieces(Program("s.nc", segs[0].start, segs), PlannerOptions(tolerance=0.2))
    assert len(pieces) == 4  # 30 mm: three parts; 5 mm: one
    parts = pieces[:3]
    assert [p.length for p in parts] == pytest.approx([10.0] * 3)
    assert [p.straight for p in parts] == [False, True, False]
    assert not pieces[3].straight  # a short line is all blends: all of its tube
    assert all(p.radius == pieces[3].radius and p.marks == [(0.0, segs[0].line)] for p in parts)
    assert np.allclose(parts[0].a, segs[0].start) and np.allclose(parts[2].b, [30, 0, 0])
    assert [p.stop_after for p in pieces] == [False, False, False, True]


def test_collinear_lines_are_split_as_one_line():
    """Collinear lines merge into one chord, which is split like a line; each part's marks
    name the move it starts in and the moves that start within it, from the part's start."""
    segs = polyline([[0, 0, 0], [15, 0, 0], [30, 0, 0], [30, 5, 0]])
    pieces = build_pieces(Program("c.nc", segs[0].start, segs), PlannerOptions(tolerance=0.2))
    assert len(pieces) == 4
    assert [p.straight for p in pieces[:3]] == [False, True, False]
    first, second = segs[0].line, segs[1].line
    assert pieces[0].marks == [(0.0, first)]
    assert pieces[1].marks == [(0.0, first), (pytest.approx(5.0), second)]
    assert pieces[2].marks == [(0.0, second)]
    bent = build_pieces(Program("b.nc", segs[0].start, polyline([[0, 0, 0], [20, 0.05, 0], [30, 0, 0]])),
                        PlannerOptions(tolerance=0.2))
    assert len(bent) == 1 and not bent[0].straight  # merged, 0.05 mm off its chord: not a line


def test_a_reversal_ends_a_run():
    """Where the path turns back on itself every plan rests: the pieces before it end at rest,
    a sharp corner that is not a reversal does not."""
    segs = polyline([[0, 0, 0], [10, 0, 0], [4, 0, 0], [4, 6, 0]])
    pieces = build_pieces(Program("r.nc", segs[0].start, segs), PlannerOptions(tolerance=0.2))
    assert [p.stop_after for p in pieces] == [True, False, True]


def test_frames_are_the_runs_so_a_committed_tail_stays_feasible():
    """A split line's middle part has collinear neighbours: its in-plane normal comes from the
    nearest turn, the same in every window. Per window, a window starting at it (its turning
    neighbour gone) took an axis out of the plane and the tail it committed became infeasible:
    sshape.ngc at 0.2 mm fell back to the safe plan four times (3.09 s)."""
    segs = polyline([[0, 0, 0], [30, 0, 0], [40, 20, 0]])
    pieces = build_pieces(Program("f.nc", segs[0].start, segs), PlannerOptions(tolerance=0.2))
    for k, (d, m1, m2) in enumerate(window.frames(pieces)):
        assert abs(m1[2]) < 1e-12 and abs(abs(m2[2]) - 1) < 1e-12, k  # in the XY plane
    whole = window.frames(pieces)
    assert not np.allclose(window.frames(pieces[1:2])[0][1], whole[1][1])  # alone: an axis, not the turn
    program = load_program(str(Path(__file__).resolve().parents[1] / "samples" / "sshape.ngc"))
    config = MachineConfig(planner=PlannerOptions(tolerance=0.2))
    assert plan_coupled(program, config).stats.fallbacks == []


def test_a_window_piece_kept_where_rounding_alone_breaks_its_commit():
    """systems.ngc at 0.2 mm, line 452: a 0.17 ms piece passed the check, but with its first
    three points recomputed from the committed state (one ulp away) its jerk was 1.0000011 of
    the limit. The commit keeps the checked points; points further off still fail."""
    piece = TubeChord(np.array([1.76524, 0.25956, -0.01]), np.array([1.62664, 0.12192, -0.01]), 0.2,
                      1.6666666666666667, False, [(0.0, 452)])
    ctrl = np.array([[1.7244094555934857, 0.22376368029198895, 0.0438527243963688],
                     [1.7244270738689198, 0.22377947327572184, 0.04385186312692942],
                     [1.724462349004882, 0.2238110632407363, 0.04385021707774423],
                     [1.7245153782877114, 0.22385845935729973, 0.04384797829665145],
                     [1.7245685233258221, 0.22390586581930064, 0.04384597063184796],
                     [1.7246040309666106, 0.22393747647519002, 0.04384478681524138],
                     [1.7246218043281176, 0.22395328325283956, 0.0438442337008544]])
    planned = ChordSpline(ctrl, 0.00017403356030304342)
    state = window.State(ctrl[0].copy(), np.array([1.214819169604141, 1.088961258187629, -0.05938643819369421]),
                         np.array([61.1497644374041, 6.335326373065717, 121.22107992058008]))
    lim = MachineConfig().limits.to_limits()
    assert _exact_ok(planned, piece, lim)
    recomputed = planned.ctrl.copy()
    recomputed[:3] = window.start_points(state, planned.duration, 7)
    assert not _exact_ok(ChordSpline(recomputed, planned.duration), piece, lim)  # the case: rounding breaks it
    assert coupled._committed(planned, state, piece, lim, "p.ngc") is planned
    moved = window.State(state.p, state.v * 1.001, state.a)  # a real mismatch is not papered over
    with pytest.raises(coupled.InfeasibleError, match="line 452"):
        coupled._committed(planned, moved, piece, lim, "p.ngc")
