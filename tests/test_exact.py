"""Exact-path planner: tables on the programmed path, limits guaranteed, ends at rest."""

from pathlib import Path

import numpy as np
import pytest

from gcodetraj.api import verification_limits
from gcodetraj.config import load_machine
from gcodetraj.emit.sample import sample
from gcodetraj.errors import ConfigError
from gcodetraj.gcode.load import load_program
from gcodetraj.plan.exact import ExactStats, _Problem, _solve_hull, plan_exact
from gcodetraj.plan.exact_path import Ease, SmoothPath, smooth_chains
from gcodetraj.plan.exact_time import PathPiece
from gcodetraj.verify import verify_table

ROOT = Path(__file__).resolve().parents[1]
NURBS = ROOT.parent / "shared" / "corpus" / "linuxcnc" / "nc_files" / "nurbs" / "G5" / "nurbs-xy.ngc"
LINE_ARC = "G21 G17 G90\nG0 X0 Y0\nF4000\nG1 X30 Y0\nG3 X40 Y10 I0 J10\nG1 X40 Y30\nM2\n"
CONFIG = load_machine(None, {"limits": {"vmax": 80, "amax": 500, "jmax": 10000}})
LIMITS = CONFIG.limits.arrays()


def _program(tmp_path, text):
    f = tmp_path / "p.ngc"
    f.write_text(text)
    return load_program(str(f))


def _check(program, plan):
    table = sample(plan.trajectory, CONFIG.planner.period)
    return table, verify_table(table, program, verification_limits(CONFIG), lambda s: 1e-6)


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
