"""Exact-path planner: tables on the programmed path, limits guaranteed, ends at rest."""

import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from gcodetraj.api import compile_program
from gcodetraj.cli import main as cli_main
from gcodetraj.config import load_machine
from gcodetraj.emit.sample import sample
from gcodetraj.emit.table_csv import read_csv
from gcodetraj.errors import ConfigError
from gcodetraj.gcode.load import load_program
from gcodetraj.geometry.arc import Arc
from gcodetraj.geometry.base import PathControl
from gcodetraj.geometry.line import Line
from gcodetraj.geometry.spline import Spline
from gcodetraj.plan import exact as exact_mod
from gcodetraj.plan.exact import (
    SUB_PLAIN,
    ExactStats,
    _Problem,
    _solve_hull,
    plan_exact,
)
from gcodetraj.plan.exact_path import (
    Chain,
    Ease,
    SmoothPath,
    Sub,
    smooth_chains,
)
from gcodetraj.plan.exact_time import PathPiece
from gcodetraj.plan.phase_plane import motion_time, speed_profile
from gcodetraj.spline.bspline import clamped_knots
from gcodetraj.verify import verify_table

ROOT = Path(__file__).resolve().parents[1]
NURBS = ROOT.parent / "shared" / "corpus" / "linuxcnc" / "nc_files" / "nurbs" / "G5" / "nurbs-xy.ngc"
LINE_ARC = "G21 G17 G90\nG0 X0 Y0\nF4000\nG1 X30 Y0\nG3 X40 Y10 I0 J10\nG1 X40 Y30\nM2\n"
CONFIG = load_machine(None, {"limits": {"vmax": 80, "amax": 500, "jmax": 10000}})
LIMITS = tuple(CONFIG.limits.to_limits())


def _program(tmp_path, text):
    f = tmp_path / "p.ngc"
    f.write_text(text)
    return load_program(str(f))


def _check(program, plan):
    table = sample(plan.trajectory, CONFIG.planner.period)
    return table, verify_table(table, program, CONFIG.limits.to_limits(), lambda s: 1e-6)


def test_line_arc_passes_verify_and_rests(tmp_path):
    program = _program(tmp_path, LINE_ARC)
    plan = plan_exact(program, CONFIG, n_spans=20)
    assert plan.stats.pieces == 3  # line | arc | line: curvature jumps at both joins
    table, check = _check(program, plan)
    assert check.ok, check.summary()
    for row in (0, -1):
        assert np.abs(table.v[row]).max() == 0.0 and np.abs(table.a[row]).max() <= 1e-12
    np.testing.assert_allclose(table.p[-1], [40, 30, 0], atol=1e-12)


@pytest.mark.skipif(not NURBS.exists(), reason="corpus not present")
def test_nurbs_passes_verify():
    program = load_program(str(NURBS))
    plan = plan_exact(program, CONFIG)
    _, check = _check(program, plan)
    assert check.ok, check.summary()


def _piece(tmp_path, n=20):
    chain = smooth_chains(_program(tmp_path, LINE_ARC))[2]  # the last line
    path = SmoothPath(chain, Ease(2 / n))
    prob = _Problem(path, n, LIMITS)
    return path, prob, _solve_hull(prob, ExactStats())


def _dense_ratios(path, alpha):
    piece = PathPiece(path, alpha)
    out = piece.evaluate(np.linspace(0.0, piece.duration, 4001))
    return [float(np.abs(out[r]).max() / LIMITS[r - 1].min()) for r in (1, 2, 3)]


def test_rigorous_bound_bounds_and_is_tight(tmp_path):
    """The bound holds densely, and is close enough to active that a bound 10 % looser in alpha
    (e.g. the thesis's neighbour pairs or its printed 1/2 in gamma) would let the motion violate."""
    path, prob, alpha = _piece(tmp_path)
    assert max(prob.ratios(alpha)[:3]) <= 1.0
    dense = _dense_ratios(path, alpha)
    assert max(dense) <= 1.0
    assert max(dense[1:]) >= 0.95
    assert max(_dense_ratios(path, alpha * 1.1)[1:]) > 1.0


def test_grid_method_violates_between_grid_points(tmp_path):
    program = _program(tmp_path, LINE_ARC)
    plan = plan_exact(program, CONFIG, method="grid", n_spans=20)
    _, check = _check(program, plan)
    failed = {c.name for c in check.checks if not c.ok}
    assert failed & {"a-column", "j-column", "v-column"}
    assert "contour" not in failed  # still on the path: only the limits break


def test_bad_options_are_clean_errors(tmp_path):
    program = _program(tmp_path, LINE_ARC)
    with pytest.raises(ConfigError):
        plan_exact(program, CONFIG, method="fast")
    with pytest.raises(ConfigError):
        plan_exact(program, CONFIG, n_spans=1)


# --- the rigorous bounds against a dense evaluation (Hypothesis) ---------------------------


DENSE = 48  # evaluation points per sub-interval, ends included


def _random_case(rng_or_draw):
    """(path, n, m, alpha) from a seed: a random cubic or quintic B-spline path in 3-D, N spans
    of alpha with m sub-intervals each, a random ramp width and random positive alpha points."""
    rng = np.random.default_rng(rng_or_draw)
    degree = int(rng.choice([3, 5]))
    n_ctrl = int(rng.integers(degree + 1, degree + 8))
    pts = rng.uniform(-30.0, 30.0, (n_ctrl, 3)) * rng.choice([0.0, 1.0], 3, p=[0.2, 0.8])
    seg = Spline(pts, degree, 1, 1e6, PathControl(), knots=clamped_knots(degree, n_ctrl))
    n, m = int(rng.integers(4, 13)), int(rng.integers(1, 5))
    path = SmoothPath(Chain([Sub(seg, 0.0, 1.0)]), Ease(float(rng.uniform(2.0 / n, 0.5))))
    alpha = rng.uniform(0.0, 1.0, n + 3) ** rng.uniform(0.5, 3.0) * 10.0 ** rng.uniform(-2.0, 3.0)
    return path, n, m, np.maximum(alpha, 1e-9)


def _bound_violations(path, n, m, alpha):
    """Sub-intervals where the dense |v|, |a| or |j| of alpha on the path exceeds the rigorous
    bound of exact._Problem (per axis); the largest dense / bound ratio over all of them."""
    prob = _Problem(path, n, LIMITS, m)
    bounds = prob.motion_bounds(alpha)
    piece = PathPiece(path, alpha)
    worst = 0.0
    for k in range(n * m):
        w = np.linspace(k, k + 1, DENSE) / (n * m)
        al, be, ga = (x[:, None] for x in piece.states(w))
        _, s1, s2, s3 = path.derivatives(w)
        dense = [np.sqrt(al) * s1, s2 * al + s1 * be, np.sqrt(al) * (s3 * al + 3.0 * s2 * be + s1 * ga)]
        for d, b in zip(dense, bounds):
            peak = np.abs(d).max(axis=0) - 1e-12 * float(b[k].max())  # rounding of the evaluation
            ratio = np.divide(peak, b[k], out=np.where(peak > 0, np.inf, 0.0), where=b[k] > 0)
            worst = max(worst, float(ratio.max()))
    return worst


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(0, 2**32 - 1))
def test_hull_bounds_hold_densely_on_random_paths(seed):
    """Every sub-interval's rigorous v, a, j bound is at least the dense maximum there."""
    assert _bound_violations(*_random_case(seed)) <= 1.0 + 1e-9


def test_tampered_gamma_bound_is_caught(monkeypatch):
    """The printed (4.27), gamma with an extra 1/2, halves the jerk bound's gamma term: the same
    dense check then finds jerk above the 'bound' (so the test above can fail)."""
    real = exact_mod.sub_operators

    def printed(n, m):
        ea, eb, eg = real(n, m)
        return ea, eb, 0.5 * eg

    honest = max(_bound_violations(*_random_case(seed)) for seed in range(12))
    assert honest <= 1.0 + 1e-9
    monkeypatch.setattr(exact_mod, "sub_operators", printed)
    tampered = max(_bound_violations(*_random_case(seed)) for seed in range(12))
    assert tampered > 1.05


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_vectorised_arc_bounds_equal_the_arcs_own_and_hold_densely(seed):
    """Arc.derivative_bounds_over (all ranges in one call) against Arc.derivative_bounds range
    by range and against dense maxima, on circles, spirals and helices in every plane."""
    rng = np.random.default_rng(seed)
    plane = str(rng.choice(["G17", "G18", "G19"]))
    start, center = rng.uniform(-20, 20, 3), rng.uniform(-20, 20, 3)
    end = center + (start - center) * rng.choice([1.0, rng.uniform(0.3, 2.0)]) + rng.uniform(-5, 5, 3) * rng.integers(0, 2)
    arc = Arc(start, end, center, plane, float(rng.uniform(-9.0, 9.0)), 1, 1e6, PathControl())
    u0 = np.sort(rng.uniform(0.0, 1.0, (40, 2)), axis=1)
    u0[:5, 1] = u0[:5, 0]  # single points too
    got = arc.derivative_bounds_over(u0[:, 0], u0[:, 1])
    own = np.stack([arc.derivative_bounds(a, b) for a, b in u0])
    scale = own.max(axis=(0, 2))[None, :, None]  # each order's amplitude: both carry 1e-12 of it
    assert np.all(np.abs(got - own) <= 1e-14 * (own + scale))
    for (a, b), bound in zip(u0, got):
        u = np.linspace(a, b, 200)
        dense = np.stack([np.abs(arc.at(u, k)).max(axis=0) for k in (1, 2, 3)])
        assert np.all(dense <= bound)


def test_line_bounds_do_not_depend_on_the_range():
    line = Line(np.array([1.0, 2.0, 3.0]), np.array([4.0, -2.0, 5.0]), 1, 1e6, PathControl())
    got = line.derivative_bounds_over(np.array([0.0, 0.3]), np.array([0.1, 0.3]))
    assert got.tolist() == [line.derivative_bounds(0.0, 0.1).tolist(), line.derivative_bounds(0.3, 0.3).tolist()]


# equal corner arcs in two quadrants between lines (the lines are closed-form S-curves)
LOOP = "G21 G17 G90\nG0 X0 Y0\nF3000\nG1 X10 Y0\nG3 X12 Y2 I0 J2\nG1 X12 Y12\nG3 X10 Y14 I-2 J0\nG1 X0 Y14\nM2\n"


def test_a_reused_solution_equals_a_fresh_one(tmp_path):
    """Equal pieces (up to rounding and the order of the axes) are solved once; each reused alpha
    is what a solve of that piece alone gives, certified on its own bounds."""
    program = _program(tmp_path, LOOP)
    plan = plan_exact(program, CONFIG)
    assert (plan.stats.nlp_solves, plan.stats.reused) == (1, 1)
    arcs = [p for p in plan.trajectory.pieces if isinstance(p, PathPiece)]
    assert len(arcs) == 2
    for piece in arcs:
        prob = _Problem(piece.path, piece.n_spans, LIMITS, SUB_PLAIN)
        fresh = _solve_hull(prob, ExactStats())
        np.testing.assert_allclose(piece.alpha, fresh, rtol=1e-12)
        assert max(prob.ratios(piece.alpha)) <= 1.0
    assert _check(program, plan)[1].ok
    other = _program(tmp_path, LOOP.replace("G3 X10 Y14 I-2 J0", "G3 X9 Y15 I-3 J0"))  # R3: a new shape
    assert plan_exact(other, CONFIG).stats.nlp_solves == 2


# --- straight lines against the analytic jerk-limited rest-to-rest time --------------------


def s_curve_time(L: float, v: float, a: float, j: float) -> float:
    """Minimum time of a rest-to-rest move over distance L with |v| <= v, |a| <= a, |j| <= j
    (the 7-phase S-curve, with the cases where v or a is not reached)."""
    if v * j >= a * a:  # a is reached on the way to v
        if L >= v * (v / a + a / j):
            return L / v + v / a + a / j
    elif L >= 2.0 * v * math.sqrt(v / j):  # v is reached before a
        return L / v + 2.0 * math.sqrt(v / j)
    if L <= 2.0 * a**3 / j**2:  # neither v nor a: four jerk phases
        return 4.0 * (L / (2.0 * j)) ** (1.0 / 3.0)
    peak = 0.5 * (-a * a / j + math.sqrt(a**4 / j**2 + 4.0 * a * L))  # a reached, v not
    return 2.0 * (peak / a + a / j)


def test_s_curve_time_cases():
    """The analytic reference itself: continuous across its cases, and the textbook values."""
    assert s_curve_time(100, 80, 500, 10000) == pytest.approx(100 / 80 + 80 / 500 + 500 / 10000)
    assert s_curve_time(100, 80, 2000, 5000) == pytest.approx(100 / 80 + 2 * math.sqrt(80 / 5000))
    assert s_curve_time(0.5, 80, 500, 10000) == pytest.approx(4 * (0.25 / 10000) ** (1 / 3))
    for v, a, j in ((80, 500, 10000), (80, 2000, 5000), (300, 200, 1e5)):
        for L in np.geomspace(1e-3, 1e3, 200):
            t0, t1 = s_curve_time(L, v, a, j), s_curve_time(L * (1 + 1e-9), v, a, j)
            assert 0 <= t1 - t0 <= 1e-6 * t0


# (L, vmax, amax, jmax): v and a reached; v reached, a not (v j < a^2); a reached, v not;
# neither (four jerk phases); a long acceleration-limited move
LINES = {"v-and-a": (100, 80, 500, 10000), "v-not-a": (100, 80, 2000, 5000), "a-not-v": (5, 80, 500, 10000),
         "jerk-only": (0.5, 80, 500, 10000), "a-limited": (300, 300, 200, 100000)}


def _line_ratio(tmp_path, case, mode):
    L, v, a, j = LINES[case]
    f = tmp_path / "line.ngc"
    f.write_text(f"G21 G90\nG0 X0 Y0\nF100000\nG1 X{L}\nM2\n")  # F far above vmax: only the limits count
    config = load_machine(None, {"limits": {"vmax": v, "amax": a, "jmax": j}})
    result = compile_program(str(f), config, mode=mode)  # raises unless the dense check passed
    return result.report["motion_time_s"] / s_curve_time(L, v, a, j)


@pytest.mark.parametrize("case", sorted(LINES))
def test_exact_mode_on_a_line_is_near_the_analytic_optimum(tmp_path, case):
    ratio = _line_ratio(tmp_path, case, "exact")
    assert 1.0 - 1e-9 <= ratio <= 1.0 + 1e-5, ratio  # the closed-form S-curve (scurve.py)


@pytest.mark.parametrize("case", sorted(LINES))
def test_coupled_mode_on_a_line_is_near_the_analytic_optimum(tmp_path, case):
    ratio = _line_ratio(tmp_path, case, "coupled")
    assert 1.0 - 1e-9 <= ratio <= 1.10, ratio


def test_exact_mode_on_a_diagonal_line(tmp_path):
    """Per-axis limits on a 3-D line: the path limits are the tightest axis's over its share."""
    f = tmp_path / "diag.ngc"
    f.write_text("G21 G90\nG0 X0 Y0 Z0\nF100000\nG1 X60 Y-40 Z20\nM2\n")
    lim = {"vmax": [80, 60, 90], "amax": [500, 800, 300], "jmax": [10000, 20000, 5000]}
    d = np.abs([60.0, -40.0, 20.0])
    L = float(np.linalg.norm(d))
    v, a, j = (min(np.array(lim[k]) / (d / L)) for k in ("vmax", "amax", "jmax"))
    result = compile_program(str(f), load_machine(None, {"limits": lim}), mode="exact")
    ratio = result.report["motion_time_s"] / s_curve_time(L, v, a, j)
    assert 1.0 - 1e-9 <= ratio <= 1.0 + 1e-5, ratio


@pytest.mark.parametrize("move, spans, within", [
    ("G2 X40 Y0 I20 J-80 F3000", 16, 1.03),  # held at F = 50 mm/s < v, little turning: few spans
    ("G2 X10 Y0 I5 J0 F600", 32, 1.03),  # held, but 180 degrees of turning keep the spans
])
def test_arcs_held_at_the_feed_take_fewer_spans(tmp_path, move, spans, within):
    program = _program(tmp_path, f"G21 G17 G90\nG0 X0 Y0\n{move}\nM2\n")
    plan = plan_exact(program, CONFIG)
    piece = plan.trajectory.pieces[-1]
    feed = float(move.split("F")[1]) / 60.0
    assert piece.n_spans == spans
    ratio = piece.duration / s_curve_time(piece.path.length, feed, 500.0, 10000.0)
    assert 1.0 - 1e-9 <= ratio <= within, ratio
    assert _check(program, plan)[1].ok


# --- baselines and options -------------------------------------------------------------

def test_grid_method_fails_verify_on_the_star(tmp_path):
    sys.path.insert(0, str(ROOT / "bench"))
    from star_sample import star_gcode

    program = _program(tmp_path, star_gcode())
    plan = plan_exact(program, CONFIG, method="grid", n_spans=30)
    _, check = _check(program, plan)
    failed = {c.name for c in check.checks if not c.ok}
    assert failed & {"a-column", "j-column"}, check.summary()
    assert "contour" not in failed
    hull = plan_exact(program, CONFIG, n_spans=30)
    assert _check(program, hull)[1].ok


TWO_BLOCKS = "G21 G17 G90\nG0 X0 Y0\nF4000\nG1 X20 Y0\nG1 X40 Y0\nM2\n"  # collinear: one smooth piece


def test_stop_mode_stops_after_every_block_and_is_slower(tmp_path):
    f = tmp_path / "two.ngc"
    f.write_text(TWO_BLOCKS)
    times = {}
    for mode in ("exact", "stop"):
        out, rep = tmp_path / f"{mode}.csv", tmp_path / f"{mode}.json"
        res = CliRunner().invoke(cli_main, ["compile", str(f), "--mode", mode, "-o", str(out), "--report", str(rep), "-q"])
        assert res.exit_code == 0, res.output
        report = json.loads(rep.read_text())
        assert report["mode"] == mode
        times[mode] = report["motion_time_s"]
        pieces = report["solver"]["pieces"]
        assert pieces == (1 if mode == "exact" else 2)
    assert times["stop"] > times["exact"] * 1.05
    table = read_csv(str(tmp_path / "stop.csv"))
    mid = np.argmin(np.abs(table.p[:, 0] - 20.0))
    assert np.abs(table.v[mid]).max() < 1.0  # at rest (within one servo step) at the block end


def test_leading_dwell_is_kept_in_exact_mode(tmp_path):
    program = _program(tmp_path, "G21 G90\nG0 X0 Y0\nG4 P0.25\nF4000\nG1 X10\nM2\n")
    plan = plan_exact(program, CONFIG)
    assert plan.trajectory.pieces[0].duration == pytest.approx(0.25)
    moving = plan_exact(_program(tmp_path, "G21 G90\nG0 X0 Y0\nF4000\nG1 X10\nM2\n"), CONFIG)
    assert plan.trajectory.duration == pytest.approx(moving.trajectory.duration + 0.25)


def test_spans_option_and_its_errors(tmp_path):
    f = tmp_path / "two.ngc"
    f.write_text(TWO_BLOCKS)
    machine = tmp_path / "m.toml"
    machine.write_text("[limits]\nvmax = 80\n\n[planner]\nexact_spans = 3\n")
    runner = CliRunner()
    res = runner.invoke(cli_main, ["compile", str(f), "--mode", "exact", "--machine", str(machine), "-o", str(tmp_path / "t.csv")])
    assert res.exit_code == 1 and not (tmp_path / "t.csv").exists()
    assert f"{machine}:5:15: error: planner.exact_spans" in res.output and "4 <= exact_spans <= 400" in res.output
    assert "Traceback" not in res.output
    machine.write_text("[planner]\nexact_spans = 12.5\n")
    res = runner.invoke(cli_main, ["compile", str(f), "--mode", "exact", "--machine", str(machine), "-o", str(tmp_path / "t.csv")])
    assert res.exit_code == 1 and f"{machine}:2:15: error" in res.output and "whole number" in res.output
    res = runner.invoke(cli_main, ["compile", str(f), "--mode", "exact", "--spans", "1000", "-o", str(tmp_path / "t.csv")])
    assert res.exit_code == 2 and "<command line>: error: planner.exact_spans" in res.output
    assert not (tmp_path / "t.csv").exists()
    machine.write_text("[planner]\nexact_spans = 24\n")
    assert load_machine(str(machine)).planner.exact_spans == 24
    plan = plan_exact(_program(tmp_path, "G21 G17 G90\nG0 X0 Y0\nF4000\nG2 X20 Y0 I10 J0\nM2\n"),
                      load_machine(str(machine)))
    assert plan.trajectory.pieces[0].n_spans == 24  # an arc (a straight chain has no spans: scurve.py)


# --- the velocity+acceleration lower bound (plan/phase_plane.py, bench/bench_exact.py) ------


def _va_bound(program, limits=LIMITS, points=8000):
    """Sum of the v+a time-optimal rest-to-rest times of exact mode's pieces (8k points per piece:
    the bound falls towards its limit as the grid is refined, so this is the harder test)."""
    return sum(motion_time(*speed_profile(SmoothPath(c, Ease(0.5)), limits, points)) for c in smooth_chains(program))


@pytest.mark.parametrize("length", [100.0, 5.0])  # v reached; v not reached (triangle)
def test_va_bound_on_a_line_is_the_trapezoid(tmp_path, length):
    program = _program(tmp_path, f"G21 G90\nG0 X0 Y0\nF100000\nG1 X{length}\nM2\n")
    v, a = 80.0, 500.0
    exact = length / v + v / a if length >= v * v / a else 2.0 * math.sqrt(length / a)
    assert _va_bound(program) == pytest.approx(exact, rel=1e-9)
    feed = _program(tmp_path, f"G21 G90\nG0 X0 Y0\nF1200\nG1 X{length}\nM2\n")  # 20 mm/s
    assert _va_bound(feed) == pytest.approx(length / 20.0 + 20.0 / a, rel=1e-9)


def _bench_program(tmp_path, name, feed):
    sys.path.insert(0, str(ROOT / "bench"))
    from butterfly_sample import butterfly_gcode
    from star_sample import star_gcode

    return _program(tmp_path, {"star": star_gcode, "butterfly": butterfly_gcode}[name](feed_mm_min=feed))


@pytest.mark.parametrize("name, feed, within", [("star", 3000, 1.06), ("butterfly", 2400, 1.06), ("star", 6000, 1.25)])
def test_exact_mode_is_never_below_the_va_bound_and_close_to_it(tmp_path, name, feed, within):
    program = _bench_program(tmp_path, name, feed)
    plan = plan_exact(program, CONFIG)
    ratio = plan.trajectory.duration / _va_bound(program)
    assert 1.0 <= ratio <= within, ratio


def test_a_motion_faster_than_the_va_bound_breaks_a_limit(tmp_path):
    """The bound is a bound, and the check of it can fail: exact mode's star sped up to 0.98 of the
    bound (alpha scaled up) breaks the velocity, acceleration or feed limit somewhere."""
    program = _bench_program(tmp_path, "star", 3000)
    plan = plan_exact(program, CONFIG)
    bound = _va_bound(program)
    piece = plan.trajectory.pieces[-1]
    scale = 0.98 * bound / piece.duration  # time scales by 1 / sqrt(alpha)
    fast = PathPiece(piece.path, piece.alpha / scale**2)
    assert fast.duration < bound
    out = fast.evaluate(np.linspace(0.0, fast.duration, 20001))
    speed = np.linalg.norm(out[1], axis=1)
    assert np.abs(out[1]).max() > 80.0 or np.abs(out[2]).max() > 500.0 or speed.max() > 50.0 * (1 + 1e-9)


@pytest.mark.skipif(not NURBS.exists(), reason="corpus not present")
def test_exact_mode_is_never_below_the_va_bound_on_a_corpus_nurbs():
    """nurbs-xy.ngc: two quadratic NURBS pieces and the rapids around them (the rapids' short moves
    are jerk-bound, so the whole program is further from the v+a bound than its curves)."""
    program = load_program(str(NURBS))
    ratio = plan_exact(program, CONFIG).trajectory.duration / _va_bound(program)
    assert 1.0 <= ratio <= 1.12, ratio
