"""gcodetraj pareto: the time-jerk front along one smooth curve (thesis ch. 3)."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from gcodetraj.api import verification_limits
from gcodetraj.cli import main
from gcodetraj.config import load_machine
from gcodetraj.emit.table_csv import read_csv
from gcodetraj.gcode.load import load_program
from gcodetraj.plan.pieces import tolerance_of
from gcodetraj.verify import verify_table

FIX = Path(__file__).parent / "fixtures"
TRIDENT = FIX / "pareto_trident.ngc"
CORPUS_NURBS = Path("/work/shared/corpus/linuxcnc/nc_files/nurbs/G5/nurbs-xy.ngc")


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("pareto")
    res = CliRunner().invoke(main, ["pareto", str(TRIDENT), "-o", str(out / "knee.csv"), "--front",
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
    check = verify_table(table, program, verification_limits(config), tolerance_of(config.planner))
    assert check.ok, check.summary()
    for row in (0, -1):
        assert np.all(np.abs(table.v[row]) <= 1e-9) and np.all(np.abs(table.a[row]) <= 1e-9)
    seg = program.segments[0]
    assert np.allclose(table.p[0], seg.start, atol=1e-9) and np.allclose(table.p[-1], seg.end, atol=1e-9)
    lim = verification_limits(config)
    assert np.all(np.abs(table.j) <= lim.jmax) and np.all(np.abs(table.a) <= lim.amax)
    assert np.all(np.abs(table.v) <= lim.vmax)


@pytest.mark.parametrize("program, words", [
    (FIX / "pareto_nurbs_c1.ngc", "not C2"),  # a quadratic NURBS: the acceleration jumps at its knots
    (CORPUS_NURBS, "one smooth feed curve"),  # the NURBS followed by rapids
])
def test_bad_program_is_a_clean_error(tmp_path, program, words):
    if not program.exists():
        pytest.skip(f"{program} not available")
    res = CliRunner().invoke(main, ["pareto", str(program), "-o", str(tmp_path / "k.csv"),
                                    "--front", str(tmp_path / "f.csv")])
    assert res.exit_code == 1
    assert words in res.output and "Traceback" not in res.output
    assert not list(tmp_path.iterdir())


def test_two_lines_are_a_clean_error(tmp_path):
    prog = tmp_path / "two.ngc"
    prog.write_text("G21 G90 F600\nG1 X10\nG1 X10 Y10\nM2\n")
    res = CliRunner().invoke(main, ["pareto", str(prog), "-o", str(tmp_path / "k.csv")])
    assert res.exit_code == 1 and "2 motion segments" in res.output
