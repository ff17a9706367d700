"""Runs of tiny G1 moves planned along a fitted curve (plan/compress.py): the fit stays within
its share of the tolerance densely, a fit that does not is refused, corners stay corners, and
the compiled table passes the dense check against the programmed moves."""

import math

import numpy as np
import pytest
from scipy.spatial import cKDTree

from gcodetraj.api import compile_program
from gcodetraj.config import load_machine
from gcodetraj.emit.table_csv import write_csv
from gcodetraj.gcode.load import load_program
from gcodetraj.plan import compress, coupled
from gcodetraj.spline.fit import Fit

LIMITS = {"vmax": [80.0] * 3, "amax": [500.0] * 3, "jmax": [10000.0] * 3}
TOL = 0.01


def config(tol=TOL):
    return load_machine(None, {"limits": LIMITS, "planner": {"tolerance": tol}})


def wavy(n, seed=3, turn_at=None, extra=""):
    """n tiny G1 moves (0.05-0.3 mm, 3 decimals) along a smoothly turning contour; a 90 degree
    corner before move ``turn_at``; ``extra`` is inserted before that move as well."""
    rng = np.random.default_rng(seed)
    heading, pos = 0.0, np.zeros(2)
    lines = ["G21 G90 G17 G94", "G0 X0 Y0 Z0", "F3000"]
    for i, step in enumerate(rng.uniform(0.05, 0.3, n)):
        heading += 0.04 * math.sin(i / 40.0)
        if i == turn_at:
            heading += math.pi / 2
            lines += [extra] if extra else []
        pos = pos + step * np.array([math.cos(heading), math.sin(heading)])
        lines.append(f"G1 X{pos[0]:.3f} Y{pos[1]:.3f}")
    return "\n".join(lines + ["M2"]) + "\n"


def program(tmp_path, text, name="run.ngc"):
    path = tmp_path / name
    path.write_text(text)
    return str(path), load_program(str(path))


def moves_of(prog, run):
    segs = prog.items[run.first:run.last + 1]
    via = np.vstack([segs[0].start] + [s.end for s in segs])
    return via[:-1], via[1:]


def point_to_segments(points, a, b, chunk=4096):
    """Distance of each point to the nearest of the segments a[i] -> b[i] (brute force)."""
    out = np.empty(len(points))
    d = b - a
    dd = np.einsum("ij,ij->i", d, d)
    for s in range(0, len(points), chunk):
        p = points[s:s + chunk, None, :]
        t = np.clip(np.einsum("pij,ij->pi", p - a, d) / dd, 0.0, 1.0)
        out[s:s + chunk] = np.linalg.norm(p - a - t[..., None] * d, axis=2).min(axis=1)
    return out


def test_the_fitted_curve_stays_within_its_share_of_the_tolerance_densely(tmp_path):
    _, prog = program(tmp_path, wavy(150))
    runs = compress.fitted_runs(prog, config().planner)
    assert len(runs) == 1 and runs[0].worst <= 1.0
    run = runs[0]
    starts, ends = moves_of(prog, run)
    allowance = compress.FIT_SHARE * TOL
    # every point of the curve (far denser than the check's own samples) near the polyline ...
    curve = run.curve.at(np.linspace(0.0, 1.0, 200_001))
    assert point_to_segments(curve, starts, ends).max() <= allowance
    # ... and every point of every move near the curve: its nearest dense sample, plus half
    # the largest gap between samples
    t = np.linspace(0.0, 1.0, 60)[:, None, None]
    on_moves = (starts[None] + t * (ends - starts)[None]).reshape(-1, 3)
    gap = np.linalg.norm(np.diff(curve, axis=0), axis=1).max()
    assert cKDTree(curve).query(on_moves)[0].max() + gap / 2 <= allowance
    # ... not only at the via-points: between them the curve is not on the polyline
    assert point_to_segments(curve, starts, ends).max() > 0.05 * allowance


def test_a_fit_off_the_moves_or_short_of_them_is_refused(tmp_path):
    _, prog = program(tmp_path, wavy(150))
    run = compress.fitted_runs(prog, config().planner)[0]
    starts, ends = moves_of(prog, run)
    allowance = compress.FIT_SHARE * TOL
    good = Fit(run.curve.control_points, run.curve.knots, run.params)
    assert compress.check_fit(good, starts, ends, allowance) <= 1.0
    # pushed sideways by 1.5 allowances over a few control points mid-run: the curve leaves the band
    ctrl = good.ctrl.copy()
    mid = len(ctrl) // 2
    ctrl[mid - 2:mid + 2, 1] += 1.5 * allowance
    assert compress.check_fit(Fit(ctrl, good.knots, good.params), starts, ends, allowance) > 1.0
    # the same curve against a last move that runs on 3 allowances further: every curve point is
    # still near a move, but the end of that move is not covered
    longer = ends.copy()
    d = (ends[-1] - starts[-1]) / np.linalg.norm(ends[-1] - starts[-1])
    longer[-1] = ends[-1] + 3 * allowance * d
    assert compress.check_fit(good, starts, longer, allowance) == math.inf


def test_a_refused_fit_plans_the_run_as_before(tmp_path, monkeypatch):
    path, _ = program(tmp_path, wavy(150))
    real = compress.fit_curve

    def off(*args, **kwargs):
        f = real(*args, **kwargs)
        ctrl = f.ctrl.copy()
        ctrl[len(ctrl) // 2, 1] += 3 * TOL
        return Fit(ctrl, f.knots, f.params)

    monkeypatch.setattr(compress, "fit_curve", off)
    result = compile_program(path, config())  # the dense check passes, or this raises
    assert result.report["solver"]["compressed_runs"] == 0
    assert result.report["solver"]["lp_solves"] > 0  # the chord windows planned it


def test_a_compressed_run_compiles_faster_in_motion_and_passes_the_dense_check(tmp_path, monkeypatch):
    path, _ = program(tmp_path, wavy(300))
    fitted = compile_program(path, config()).report
    assert fitted["solver"]["compressed_runs"] == 1
    assert fitted["max_contour_error_ratio"] <= compress.FIT_SHARE + 1e-6  # the table is on the fit
    monkeypatch.setattr(compress, "MIN_RUN", 10**9)
    chords = compile_program(path, config()).report
    assert chords["solver"]["compressed_runs"] == 0
    assert fitted["motion_time_s"] < chords["motion_time_s"]


def test_a_corner_the_tolerance_cannot_round_stays_a_corner(tmp_path):
    path, prog = program(tmp_path, wavy(120, turn_at=60))
    runs = compress.fitted_runs(prog, config().planner)
    corner_item = next(i for i, item in enumerate(prog.items) if getattr(item, "line", 0) == 3 + 60 + 1)
    assert [(r.first, r.last) for r in runs] == [(runs[0].first, corner_item - 1), (corner_item, runs[1].last)]
    vertex = prog.items[corner_item].start
    table = compile_program(path, config()).table
    assert np.linalg.norm(table.p - vertex, axis=1).min() <= 1e-6  # at rest on the vertex
    # a turn the fit can round is no corner; the same turn on long enough moves is
    seg = prog.items[corner_item - 2]
    assert not compress._corner(prog.items[corner_item - 3], seg, TOL)
    assert compress._corner(prog.items[corner_item - 1], prog.items[corner_item], TOL)


@pytest.mark.parametrize("extra", ["F1500", "M8", "G4 P0.1", "G0 X-1", "M0"])
def test_feed_changes_m_codes_dwells_rapids_and_stops_end_a_run(tmp_path, extra):
    lines = wavy(120).splitlines()
    lines.insert(3 + 60, extra)
    _, prog = program(tmp_path, "\n".join(lines) + "\n")
    runs = compress.find_runs(prog, config().planner)
    inserted = 3 + 60 + 1  # its source line
    assert len(runs) == 2
    assert prog.items[runs[0][1]].line < inserted < prog.items[runs[1][0]].line


def test_compressed_output_is_byte_identical(tmp_path):
    path, _ = program(tmp_path, wavy(150))
    out = []
    for k in range(2):
        result = compile_program(path, config())
        target = tmp_path / f"out{k}.csv"
        write_csv(result.table, str(target))
        out.append(target.read_bytes())
    assert out[0] == out[1]


def test_where_merged_chords_are_long_the_faster_of_both_plans_is_kept(tmp_path, monkeypatch):
    path, prog = program(tmp_path, wavy(150))
    assert [r.compare for r in compress.fitted_runs(prog, config(0.01).planner)] == [False]
    assert [r.compare for r in compress.fitted_runs(prog, config(0.2).planner)] == [True]  # ~13 moves a chord
    both = compile_program(path, config(0.2)).report["motion_time_s"]
    monkeypatch.setattr(compress, "MIN_RUN", 10**9)
    chords = compile_program(path, config(0.2)).report["motion_time_s"]
    monkeypatch.setattr(compress, "MIN_RUN", 24)
    monkeypatch.setattr(compress, "CHORD_MOVES", math.inf)
    fitted = compile_program(path, config(0.2)).report["motion_time_s"]
    assert both == min(chords, fitted) and chords != fitted


def test_each_stretch_keeps_the_faster_of_its_plans_and_the_others_are_not_planned_again(tmp_path, monkeypatch):
    """A compared fit and a stretch without fits, between programmed stops: only the compared
    stretch is planned a second time (without its fit), and the whole plan is no slower than
    either choice made for the program as a whole."""
    lines = wavy(150).splitlines()[:-1] + ["G4 P0.1", "G1 X0 Y0", "G1 X20 Y5", "M2"]
    path, prog = program(tmp_path, "\n".join(lines) + "\n")
    assert [r.compare for r in compress.fitted_runs(prog, config(0.2).planner)] == [True]
    planned = []
    real = coupled.plan_run
    monkeypatch.setattr(coupled, "plan_run", lambda run, *a: planned.append(run.fitted is not None) or real(run, *a))
    both = compile_program(path, config(0.2)).report["motion_time_s"]
    assert planned == [True, False, False]  # the fit, the lines after the dwell; the fit's stretch again as chords
    monkeypatch.setattr(coupled, "plan_run", real)
    monkeypatch.setattr(compress, "MIN_RUN", 10**9)
    chords = compile_program(path, config(0.2)).report["motion_time_s"]
    monkeypatch.setattr(compress, "MIN_RUN", 24)
    monkeypatch.setattr(compress, "CHORD_MOVES", math.inf)
    fitted = compile_program(path, config(0.2)).report["motion_time_s"]
    assert both <= min(chords, fitted) + 1e-12
