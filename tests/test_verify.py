import dataclasses
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from gcodetraj import verify as verify_module
from gcodetraj.emit.sample import Table, TableFormatError, sample, sample_times
from gcodetraj.geometry.base import PathControl, Program
from gcodetraj.geometry.line import Line
from gcodetraj.trajectory import Trajectory, TrajectoryPiece
from gcodetraj.verify import verify_table

H = 0.001
TOL = 0.05
SQUARE = [(0, 0, 0), (20, 0, 0), (20, 10, 0), (0, 10, 2), (0, 0, 0)]


def _profile(tau):
    """Quintic rest-to-rest: s, s', s'', s''' in normalised time."""
    return (10 * tau**3 - 15 * tau**4 + 6 * tau**5, 30 * tau**2 - 60 * tau**3 + 30 * tau**4,
            60 * tau - 180 * tau**2 + 120 * tau**3, 60 - 360 * tau + 360 * tau**2)


def analytic_table(points, durations, lines) -> Table:
    """Each straight segment from rest to rest along the quintic; exact values, no splines."""
    points = np.asarray(points, float)
    durations = np.asarray(durations, float)
    ends = np.cumsum(durations)
    starts = ends - durations
    t = sample_times(float(ends[-1]), H)
    k = np.clip(np.searchsorted(starts, t, side="right") - 1, 0, len(durations) - 1)
    T = durations[k][:, None]
    tau = np.clip((t - starts[k]) / T[:, 0], 0, 1)
    tau[-1] = 1.0
    s = _profile(tau)
    d = points[1:][k] - points[:-1][k]
    p = points[k] + s[0][:, None] * d
    v, a, j = (s[r][:, None] * d / T**r for r in (1, 2, 3))
    return Table(t, p, v, a, j, np.asarray(lines)[k], {"period_s": H, "source": "t.nc", "motion_time_s": ends[-1]})


def program(points, lines, feed=1000.0) -> Program:
    segs = [Line(a, b, n, feed, PathControl()) for a, b, n in zip(points[:-1], points[1:], lines)]
    return Program("t.nc", np.asarray(points[0], float), segs)


def limits_of(table: Table, margin=1.05):
    return SimpleNamespace(**{k: np.abs(getattr(table, c)).max(axis=0) * margin + 1e-3
                              for k, c in (("vmax", "v"), ("amax", "a"), ("jmax", "j"))})


def square():
    lines = [10, 11, 12, 13]
    table = analytic_table(SQUARE, [1.0, 0.7, 1.2, 0.8], lines)
    return table, program(SQUARE, lines), limits_of(table)


def check(table, prog, limits, tol=TOL):
    return verify_table(table, prog, limits, lambda seg: tol)


def failed(result):
    return {c.name for c in result.checks if not c.ok}


def edited(table, **columns):
    return dataclasses.replace(table, **columns)


def test_correct_table_passes_every_check():
    result = check(*square())
    assert result.ok, result.summary()
    names = [c.name for c in result.checks]
    assert names == ["period", "rest", "velocity-from-positions", "acceleration-from-positions",
                     "jerk-from-positions", "v-column", "a-column", "j-column", "feed", "v-consistency",
                     "a-consistency", "j-consistency", "contour", "coverage", "order"]
    assert all(c.worst_ratio <= 1 for c in result.checks)
    text = result.summary()
    assert text.startswith("verify: OK") and len(text.splitlines()) == len(names) + 1


def test_velocity_spike_fails_from_positions():
    table, prog, limits = square()
    p = table.p.copy()
    p[300, 0] += 0.2  # along the first segment: still on the path
    result = check(edited(table, p=p), prog, limits)
    assert "velocity-from-positions" in failed(result) and "contour" not in failed(result)
    bad = next(c for c in result.checks if c.name == "velocity-from-positions")
    assert "row 29" in bad.where and "line 10" in bad.where and bad.worst_ratio > 1


def test_shifted_path_fails_contour():
    table, prog, limits = square()
    result = check(edited(table, p=table.p + [0, 0, 1.5 * TOL]), prog, limits)
    assert "contour" in failed(result)
    contour = next(c for c in result.checks if c.name == "contour")
    assert contour.detail["max_error_mm"] == pytest.approx(1.5 * TOL)


def test_contour_accepts_any_candidate_within_its_own_tolerance():
    corner = [(0, 0, 0), (10, 0, 0), (10, 10, 0)]
    table = analytic_table(corner, [0.6, 0.6], [10, 11])
    rapid = Line(corner[0], corner[1], 10, np.inf, PathControl(), kind="rapid")
    feed = Line(corner[1], corner[2], 11, 1000.0, PathControl())
    prog = Program("t.nc", np.zeros(3), [rapid, feed])
    tolerance = {"rapid": 0.5, "line": 0.05}
    near_corner = (table.line == 11) & (table.p[:, 1] < 0.3)
    inside_rapid = table.p.copy()
    inside_rapid[near_corner, 0] += 0.1  # nearer the feed move, but inside the rapid's band
    assert "contour" not in failed(verify_table(edited(table, p=inside_rapid), prog, limits_of(table),
                                                lambda seg: tolerance[seg.kind]))
    outside = table.p.copy()
    outside[near_corner, 0] += 0.6  # outside both bands
    assert "contour" in failed(verify_table(edited(table, p=outside), prog, limits_of(table),
                                            lambda seg: tolerance[seg.kind]))


def test_skipped_stretch_fails_coverage():
    # The program has an out-and-back spur the table never drives; everything else is clean.
    driven = [(0, 0, 0), (20, 0, 0), (20, 10, 0)]
    table = analytic_table(driven, [1.0, 0.7], [10, 13])
    spur = [(0, 0, 0), (20, 0, 0), (25, 0, 0), (20, 0, 0), (20, 10, 0)]
    result = check(table, program(spur, [10, 11, 12, 13]), limits_of(table))
    assert failed(result) == {"coverage"}
    cover = next(c for c in result.checks if c.name == "coverage")
    assert cover.detail["uncovered"] > 0


def test_out_of_order_traversal_fails_order():
    there_and_back = [(0, 0, 0), (10, 0, 0), (0, 0, 0), (10, 0, 0)]
    table = analytic_table(there_and_back, [0.8, 0.8, 0.8], [12, 11, 10])  # labels reversed
    result = check(table, program(there_and_back, [10, 11, 12]), limits_of(table))
    assert failed(result) == {"order"}


def test_not_at_rest_at_the_end_fails_rest():
    table, prog, limits = square()
    cut = len(table) - 150
    short = Table(table.t[:cut], table.p[:cut], table.v[:cut], table.a[:cut], table.j[:cut], table.line[:cut],
                  table.meta)
    assert "rest" in failed(check(short, prog, limits))


def test_wrong_derivative_columns_fail_consistency():
    table, prog, limits = square()
    loose = SimpleNamespace(vmax=limits.vmax * 2, amax=limits.amax * 2, jmax=limits.jmax)
    assert "v-consistency" in failed(check(edited(table, v=table.v * 1.02), prog, loose))
    assert failed(check(edited(table, a=table.a * 1.05), prog, loose)) == {"a-consistency"}
    late = np.vstack([table.a[:1], table.a[:-1]])  # acceleration one row late
    assert "a-consistency" in failed(check(edited(table, a=late), prog, loose))


def test_jagged_acceleration_column_fails_j_consistency():
    table, prog, limits = square()
    a = table.a.copy()
    a[1000:1100:2] += limits.jmax * H * 1.5
    result = check(edited(table, a=a), prog, SimpleNamespace(vmax=limits.vmax, amax=limits.amax * 2,
                                                              jmax=limits.jmax))
    assert "j-consistency" in failed(result)


def test_limits_and_feed():
    table, prog, limits = square()
    tight = SimpleNamespace(vmax=limits.vmax, amax=limits.amax, jmax=limits.jmax * 0.8)
    assert {"jerk-from-positions", "j-column"} <= failed(check(table, prog, tight))
    slow = program(SQUARE, [10, 11, 12, 13], feed=20.0)
    assert failed(check(table, slow, limits)) == {"feed"}


def test_uneven_period_fails():
    table, prog, limits = square()
    t = table.t.copy()
    t[500] += 1e-6
    assert "period" in failed(check(edited(table, t=t), prog, limits))


def test_non_finite_and_missing_period():
    table, prog, limits = square()
    p = table.p.copy()
    p[3, 1] = np.nan
    result = check(edited(table, p=p), prog, limits)
    assert not result.ok and failed(result) == {"finite"}
    with pytest.raises(TableFormatError, match="period"):
        check(edited(table, meta={}), prog, limits)


def test_blended_corner_from_a_real_trajectory_passes():
    # A cubic B-spline that rounds the corner (10, 0) -> (10, 10), sampled by the emitter.
    along = np.linspace(0, 10, 21)
    ctrl = np.vstack([[[0, 0, 0]] * 2, np.c_[along, 0 * along, 0 * along], np.c_[10 + 0 * along, along, 0 * along][1:],
                      [[10, 10, 0]] * 2])
    tau_corner = 0.5  # the corner control point is the middle one
    traj = Trajectory([TrajectoryPiece(ctrl, 1.5, 3, ((0.0, 20), (tau_corner, 21)))])
    table = sample(traj, H)
    prog = program([(0, 0, 0), (10, 0, 0), (10, 10, 0)], [20, 21])
    # it comes within 0.083 mm of the segments and 0.118 mm of the corner point itself
    result = check(table, prog, limits_of(table), tol=0.125)
    assert result.ok, result.summary()
    assert failed(check(table, prog, limits_of(table), tol=0.1)) == {"coverage"}
    assert failed(check(table, prog, limits_of(table), tol=0.08)) == {"contour", "coverage"}


def test_many_segments_in_small_chunks(monkeypatch):
    rng = np.random.default_rng(7)
    points = np.vstack([[0, 0, 0], np.cumsum(rng.normal(size=(400, 3)), axis=0)])
    lines = np.arange(400) + 1
    table = analytic_table(points, np.full(400, 0.02), lines)
    prog, limits = program(points, lines), limits_of(table)
    whole = check(table, prog, limits, tol=0.01)
    monkeypatch.setattr(verify_module, "PAIR_CHUNK", 64)
    pieces = check(table, prog, limits, tol=0.01)
    assert whole.ok and pieces.ok
    assert [c.worst_ratio for c in whole.checks] == [c.worst_ratio for c in pieces.checks]


def test_ratios_below_one_never_print_as_one():
    from gcodetraj.verify import format_ratio

    assert format_ratio(0.999999) == "0.999999" and format_ratio(0.9999999996) == "0.9999999996"
    assert format_ratio(0.5) == "0.5" and format_ratio(1.0) == "1" and format_ratio(1.23456) == "1.235"


def test_verify_warns_when_the_table_is_from_another_program(tmp_path):
    from click.testing import CliRunner

    from gcodetraj.cli import main

    samples = Path(__file__).resolve().parents[1] / "samples"
    table = tmp_path / "pocket.csv"
    assert CliRunner().invoke(main, ["compile", str(samples / "pocket.ngc"), "-o", str(table), "-q"]).exit_code == 0
    res = CliRunner().invoke(main, ["verify", str(samples / "tut.ngc"), str(table)])
    assert res.exit_code == 1
    assert f"{table}: warning: the table was made from pocket.ngc, not from tut.ngc" in res.output
    same = CliRunner().invoke(main, ["verify", str(samples / "pocket.ngc"), str(table)])
    assert same.exit_code == 0 and "warning" not in same.output
