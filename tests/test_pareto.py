"""gcodetraj pareto: the time-jerk front along one smooth curve (thesis ch. 3)."""

from __future__ import annotations

import csv
import json
import os
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from gcodetraj.cli import main
from gcodetraj.config import load_machine
from gcodetraj.emit.table_csv import read_csv
from gcodetraj.gcode.load import load_program
from gcodetraj.spline.bspline import basis_matrix
from gcodetraj.verify import verify_table

FIX = Path(__file__).parent / "fixtures"
TRIDENT = FIX / "pareto_trident.ngc"
CORPUS = Path(os.environ.get("GCODETRAJ_CORPUS") or Path(__file__).resolve().parents[2] / "shared" / "corpus")
CORPUS_NURBS = CORPUS / "linuxcnc" / "nc_files" / "nurbs" / "G5" / "nurbs-xy.ngc"


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("pareto")
    res = CliRunner().invoke(main, ["pareto", str(TRIDENT), "--plimit", "0.05", "-o", str(out / "knee.csv"), "--front",
                                    str(out / "front.csv"), "--report", str(out / "r.json")])
    assert res.exit_code == 0, res.output
    with open(out / "front.csv") as f:
        rows = list(csv.reader(f))
    return {"dir": out, "header": rows[0], "front": np.array(rows[1:], float),
            "report": json.loads((out / "r.json").read_text()), "table": read_csv(out / "knee.csv")}


def test_front_is_monotone(run):
    assert run["header"] == ["omega", "t_f", "jerk_integral"]
    front = run["front"]
    assert len(front) >= 5
    assert np.all(np.diff(front[:, 1]) > 0), "t_f must rise along the front"
    assert np.all(np.diff(front[:, 2]) < 0), "J must fall along the front"
    assert front[0, 0] == 0.0 and front[-1, 0] == 1.0  # both anchors
    assert len(run["report"]["points"]) == len(front)


def test_knee_is_on_the_front_and_nearest_the_origin(run):
    rep, front = run["report"], run["front"]
    knee = rep["knee"]
    hit = np.flatnonzero(np.isclose(front[:, 0], knee["omega"], rtol=0, atol=0))
    assert len(hit) == 1
    assert front[hit[0], 1] == knee["t_f"] and front[hit[0], 2] == knee["jerk_integral"]
    dist = [np.hypot(*p["normalised"]) for p in rep["points"]]
    assert np.argmin(dist) == hit[0]
    assert rep["chosen"]["omega"] == knee["omega"]
    assert run["table"].t[-1] == pytest.approx(knee["t_f"], abs=1e-12)


def test_knee_table_passes_verify_and_rests(run):
    table = run["table"]
    program = load_program(str(TRIDENT))
    config = load_machine(None)
    check = verify_table(table, program, config.limits.to_limits(), config.planner.tolerance_for)
    assert check.ok, check.summary()
    for row in (0, -1):
        assert np.all(np.abs(table.v[row]) <= 1e-9) and np.all(np.abs(table.a[row]) <= 1e-9)
    seg = program.segments[0]
    assert np.allclose(table.p[0], seg.start, atol=1e-9) and np.allclose(table.p[-1], seg.end, atol=1e-9)
    lim = config.limits.to_limits()
    assert np.all(np.abs(table.j) <= lim.jmax) and np.all(np.abs(table.a) <= lim.amax)
    assert np.all(np.abs(table.v) <= lim.vmax)


@pytest.mark.parametrize("program, words", [
    (FIX / "pareto_nurbs_c1.ngc", "not C2"),  # a quadratic NURBS: the acceleration jumps at its knots
    (CORPUS_NURBS, "one smooth feed curve"),  # the NURBS followed by rapids
    (TRIDENT, "refits via-points"),  # --reparam linear needs via-points
])
def test_bad_program_is_a_clean_error(tmp_path, program, words):
    if not program.exists():
        pytest.skip(f"{program} not available")
    flags = ["--reparam", "linear"] if words == "refits via-points" else []
    res = CliRunner().invoke(main, ["pareto", str(program), *flags, "-o", str(tmp_path / "k.csv"),
                                    "--front", str(tmp_path / "f.csv")])
    assert res.exit_code == 1
    assert words in res.output and "Traceback" not in res.output
    assert not list(tmp_path.iterdir())


def test_two_lines_are_a_clean_error(tmp_path):
    prog = tmp_path / "two.ngc"
    prog.write_text("G21 G90 F600\nG1 X10\nG1 X10 Y10\nM2\n")
    res = CliRunner().invoke(main, ["pareto", str(prog), "-o", str(tmp_path / "k.csv")])
    assert res.exit_code == 1 and "3 via-points are too few" in res.output


# --- a G1 chain of via-points: the S-shape (thesis ch. 3.5.2, our reconstruction) --------------

SSHAPE = Path(__file__).resolve().parents[1] / "samples" / "sshape.ngc"
S_LIMITS = ["--vmax", "80", "--amax", "500", "--jmax", "20000"]
# fewer points than the bench, same path; the S-shape's via-points are its design intent
S_FAST = [*S_LIMITS, "--tmax", "6", "--ctrl", "12", "--plimit", "0.05", "--path", "fit"]


def _pareto(out: Path, name: str, *flags) -> dict:
    res = CliRunner().invoke(main, ["pareto", str(SSHAPE), *flags, "-o", str(out / f"{name}-knee.csv"),
                                    "--front", str(out / f"{name}-front.csv"), "--report", str(out / f"{name}.json")])
    assert res.exit_code == 0, res.output
    front = np.loadtxt(out / f"{name}-front.csv", delimiter=",", skiprows=1, ndmin=2)
    return {"out": res.output, "front": front, "report": json.loads((out / f"{name}.json").read_text()),
            "knee": out / f"{name}-knee.csv"}


@pytest.fixture(scope="module")
def sshape(tmp_path_factory):
    out = tmp_path_factory.mktemp("sshape")
    return {"dir": out, "bspline": _pareto(out, "bspline", *S_FAST),
            "linear": _pareto(out, "linear", *S_FAST, "--reparam", "linear")}


def test_fitted_front_is_monotone_and_the_fit_is_reported(sshape):
    run = sshape["bspline"]
    front = run["front"]
    assert len(front) >= 5 and front[0, 0] == 0.0 and front[-1, 0] == 1.0
    assert np.all(np.diff(front[:, 1]) > 0) and np.all(np.diff(front[:, 2]) < 0)
    fit = run["report"]["fit"]
    assert fit["method"] == "interpolate" and fit["via_points"] == 9 and fit["n_ctrl"] == 9
    assert fit["via_residual_mm"] <= 1e-9
    assert 0.5 < fit["max_deviation_mm"] < 5.0  # the curve bulges between via-points on R30 arcs
    assert f"max deviation from the G1 polyline {fit['max_deviation_mm']:.4g} mm" in run["out"]


def _verify(program, table, tol) -> tuple[int, str]:
    res = CliRunner().invoke(main, ["verify", str(program), str(table), *S_LIMITS, "--tol", repr(tol)])
    return res.exit_code, res.output


@pytest.mark.parametrize("mode", ["bspline", "linear"])
def test_fitted_knee_passes_verify_as_recorded_and_rests(sshape, mode, tmp_path):
    """A --path fit table says so in its header, and verify checks it against the fitted curve
    (the default tolerance passes); without that line it is judged against the G1 moves, which
    the curve leaves by the fit's deviation, and fails."""
    run = sshape[mode]
    dev = run["report"]["fit"]["max_deviation_mm"]
    text = run["knee"].read_text()
    assert "# path: fit\n" in text
    code, out = _verify(SSHAPE, run["knee"], 0.2)
    assert code == 0, out
    bare = tmp_path / "bare.csv"
    bare.write_text(text.replace("# path: fit\n", ""))
    code, out = _verify(SSHAPE, bare, 0.5 * dev)
    assert code == 1 and "FAIL contour" in out
    table = read_csv(run["knee"])
    for row in (0, -1):
        assert np.all(np.abs(table.v[row]) <= 1e-9) and np.all(np.abs(table.a[row]) <= 1e-9)
    assert np.allclose(table.p[0], 0.0, atol=1e-9) and np.allclose(table.p[-1], [0, 120, 0], atol=1e-9)


def test_a_chain_the_fit_leaves_is_refused_unless_the_fit_is_the_path(tmp_path):
    """By default the G1 moves are the path: a fit 2.5 mm off them is refused before planning,
    naming the move and the way out; nothing is written."""
    res = CliRunner().invoke(main, ["pareto", str(SSHAPE), *S_LIMITS, "-o", str(tmp_path / "k.csv"),
                                    "--front", str(tmp_path / "f.csv")])
    assert res.exit_code == 1, res.output
    assert "sshape.ngc:11:1: error: the curve fitted through the via-points is 2.465 mm from the G1 moves" in res.output
    assert "--path fit" in res.output and not list(tmp_path.iterdir())


def test_a_chain_the_fit_follows_within_tolerance_plans_along_the_moves(tmp_path):
    """Dense via-points on a gentle arc: the fit stays within 0.2 mm of the moves, the table
    passes verify against the program itself, and records path: moves."""
    angles = np.linspace(0.0, 0.5 * np.pi, 13)
    pts = [(40 * np.sin(a), 40 * (1 - np.cos(a))) for a in angles[1:]]
    prog = tmp_path / "arc.ngc"
    prog.write_text("G21 G90 F3000\n" + "".join(f"G1 X{x:.4f} Y{y:.4f}\n" for x, y in pts) + "M2\n")
    knee = tmp_path / "k.csv"
    res = CliRunner().invoke(main, ["pareto", str(prog), *S_LIMITS, "--ctrl", "12", "--plimit", "0.05",
                                    "-o", str(knee), "--front", str(tmp_path / "f.csv")])
    assert res.exit_code == 0, res.output
    assert "# path: moves\n" in knee.read_text()
    code, out = _verify(prog, knee, 0.2)
    assert code == 0, out


def test_a_faster_copy_of_the_knee_fails_verify(sshape, tmp_path):
    """verify can fail: the same samples in 0.8 of the time break the limits."""
    from gcodetraj.emit.table_csv import write_csv

    run = sshape["bspline"]
    t = read_csv(run["knee"])
    meta = {**t.meta, "period_s": float(t.meta["period_s"]) * 0.8}
    write_csv(replace(t, t=t.t * 0.8, v=t.v / 0.8, a=t.a / 0.64, j=t.j / 0.512, meta=meta), str(tmp_path / "fast.csv"))
    code, out = _verify(SSHAPE, tmp_path / "fast.csv", run["report"]["fit"]["max_deviation_mm"] * 1.01 + 1e-3)
    assert code == 1, out


def test_bspline_front_beats_the_linear_baseline(sshape):
    """Measured on the S-shape (16 or 12 control points): the linear knee is slower and jerkier, and at
    every t_f both fronts reach, the B-spline front has the smaller J (its front, linearly interpolated,
    bounds it from above). With 9 control points the linear knee is faster (4.30 s against 4.79 s), so this
    is a property of these settings, not a theorem."""
    b, lin = sshape["bspline"], sshape["linear"]
    kb, kl = b["report"]["knee"], lin["report"]["knee"]
    assert lin["report"]["reparam"] == "linear" and lin["report"]["lambda"] > 0
    assert kl["t_f"] > 1.05 * kb["t_f"] and kl["jerk_integral"] > kb["jerk_integral"]
    tb, Jb = b["front"][:, 1], b["front"][:, 2]
    overlap = lin["front"][(lin["front"][:, 1] >= tb[0]) & (lin["front"][:, 1] <= tb[-1])]
    assert len(overlap) >= 5
    assert np.all(np.interp(overlap[:, 1], tb, Jb) < overlap[:, 2])
    # the linear front is J = C t_f^-5 exactly, from t_f = 1 / lambda
    C = lin["front"][:, 2] * lin["front"][:, 1]**5
    assert np.allclose(C, C[0], rtol=1e-12) and lin["front"][0, 1] == pytest.approx(1 / lin["report"]["lambda"])


def test_output_is_byte_identical_on_rerun_and_plot_is_written(sshape, tmp_path):
    pytest.importorskip("matplotlib")
    again = _pareto(tmp_path, "bspline", *S_FAST, "--plot", str(tmp_path / "fig"),
                    "--baseline", str(sshape["dir"] / "linear-front.csv"))
    for name in ("bspline-knee.csv", "bspline-front.csv", "bspline.json"):
        assert (tmp_path / name).read_bytes() == (sshape["dir"] / name).read_bytes(), name
    png = tmp_path / "fig" / "sshape-pareto.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert again["report"]["knee"] == sshape["bspline"]["report"]["knee"]


def test_bad_baseline_front_writes_nothing(tmp_path):
    pytest.importorskip("matplotlib")
    bad = tmp_path / "bad.csv"
    bad.write_text("omega,t_f,jerk_integral\n0,1,x\n")
    res = CliRunner().invoke(main, ["pareto", str(SSHAPE), *S_FAST, "-o", str(tmp_path / "k.csv"), "--front",
                                    str(tmp_path / "f.csv"), "--plot", str(tmp_path / "fig"), "--baseline", str(bad)])
    assert res.exit_code == 1 and f"{bad}:2:1: error: expected three numbers" in res.output
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.csv"]


# --- the guarantee: per-span path bounds, post-solve stretch, dense check ----------------------

def _sshape_curve():
    from gcodetraj.plan.pareto_path import pareto_curve

    return pareto_curve(load_program(str(SSHAPE)), str(SSHAPE))


def _limits():
    from gcodetraj.limits import Limits

    return Limits(np.full(3, 80.0), np.full(3, 500.0), np.full(3, 20000.0))


def _dense_ratio(seg, point, n=40001) -> float:
    from gcodetraj.plan.pareto import ReparamPiece

    _, v, a, j = ReparamPiece(seg, point.ctrl, point.t_f).evaluate(np.linspace(0.0, point.t_f, n))
    return float(max(np.abs(v).max() / 80, np.abs(a).max() / 500, np.abs(j).max() / 20000))


def _small_front(**kw):
    from gcodetraj.plan.pareto import plan_pareto

    seg = _sshape_curve().seg
    return seg, plan_pareto(seg, _limits(), 6.0, None, 9, 0.2, **kw)


def test_limits_hold_under_a_dense_check():
    seg, res = _small_front()
    assert len(res.points) >= 3
    for q in res.points:
        assert _dense_ratio(seg, q) <= 1.0
    assert _dense_ratio(seg, res.points[0]) > 0.5  # and the fastest point uses the limits


def test_under_estimated_path_bounds_break_the_dense_check(monkeypatch):
    """The dense check can fail: path bounds at 40% of the truth let the plan break the limits."""
    from gcodetraj.plan import pareto

    real = pareto._Problem.span_bounds
    monkeypatch.setattr(pareto._Problem, "span_bounds", lambda self, c: 0.4 * real(self, c))
    seg, res = _small_front()
    assert _dense_ratio(seg, res.points[0]) > 1.0


def test_post_solve_stretch_restores_the_limits(monkeypatch):
    """Constraints aimed 30% beyond the limits: the rigorous re-check stretches t_f; without it the limits break."""
    from gcodetraj.plan import pareto

    monkeypatch.setattr(pareto, "SAFETY", 1.3)
    seg = _sshape_curve().seg
    prob = pareto._Problem(seg, _limits(), 9)
    c0 = pareto._greville(9)
    c0[:3], c0[-3:] = 0.0, 1.0
    start = pareto.ParetoPoint(0.0, 2 * prob.needed_T(c0), 0.0, c0)
    fastest = prob.solve(start, [1.0, 0.0, 0.0, 1.0, 0.0, 1.0, 0.0], 100.0, False, 0.0)  # minimum time
    assert fastest.stretched > 1.01
    assert _dense_ratio(seg, fastest) <= 1.0
    unstretched = pareto.ParetoPoint(0.0, fastest.t_f / fastest.stretched, 0.0, fastest.ctrl)
    assert _dense_ratio(seg, unstretched) > 1.0


def test_span_bounds_are_rigorous_and_tighter_than_the_whole_curve():
    from gcodetraj.plan.pareto import N_CTRL, _greville, _Problem

    seg = _sshape_curve().seg
    prob = _Problem(seg, _limits(), N_CTRL)
    rng = np.random.default_rng(5)
    c = np.sort(np.r_[np.zeros(3), rng.uniform(0, 1, N_CTRL - 6), np.ones(3)])  # a monotone u(tau)
    S = prob.span_bounds(c)
    assert np.all(S <= prob.bounds[:, :, None] * (1 + 1e-12)) and np.any(S < 0.8 * prob.bounds[:, :, None])
    knots = np.unique(prob.knots)

    def sampled(u):
        return np.stack([np.abs(seg.at(np.clip(u, 0, 1), r)).max(axis=0) for r in (1, 2, 3)])

    for i in range(len(knots) - 1):
        tau = np.linspace(knots[i], knots[i + 1], 400)
        assert np.all(sampled(basis_matrix(prob.knots, 5, tau) @ c) <= S[:, :, i] + 1e-9)
    whole = sampled(np.linspace(0, 1, 4001))  # the check can fail: a span's bound does not hold elsewhere
    assert any(not np.all(whole <= S[:, :, i] + 1e-9) for i in range(len(knots) - 1))
    assert np.allclose(basis_matrix(prob.knots, 5, [0.3, 0.7]) @ _greville(N_CTRL), [0.3, 0.7])


def test_per_span_bounds_beat_whole_curve_bounds(monkeypatch):
    """The per-span path bounds are the point: with the whole curve's bounds on every span the fastest
    motion is slower (both are rigorous; the dense check holds for both)."""
    from gcodetraj.plan import pareto

    seg, per_span = _small_front()
    monkeypatch.setattr(pareto._Problem, "span_bounds",
                        lambda self, c: np.repeat(self.bounds[:, :, None], self.n_spans, axis=2))
    _, whole = _small_front()
    assert per_span.points[0].t_f < 0.95 * whole.points[0].t_f
    assert _dense_ratio(seg, whole.points[0]) <= 1.0
