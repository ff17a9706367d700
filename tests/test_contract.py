"""One contract for every planner: on every sample, the table passes the independent check, rests
at both ends, is byte-identical when compiled again, and its report agrees with it."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from gcodetraj.api import MODES
from gcodetraj.cli import main
from gcodetraj.config import load_machine
from gcodetraj.emit.table_csv import read_csv

SAMPLES = Path(__file__).resolve().parents[1] / "samples"
PROGRAMS = ("tut.ngc", "pocket.ngc", "star.ngc")
GUARANTEED = [m for m in MODES if m != "grid"]  # grid is the violating baseline: refused below
REST = 1e-9


def _compile(tmp_path: Path, program: str, mode: str, tag: str):
    table, report = tmp_path / f"{tag}.csv", tmp_path / f"{tag}.json"
    res = CliRunner().invoke(main, ["compile", str(SAMPLES / program), "--mode", mode, "-o", str(table),
                                    "--report", str(report), "-q"])
    return res, table, report


@pytest.fixture(scope="module", params=[(p, m) for p in PROGRAMS for m in GUARANTEED], ids=lambda pm: f"{pm[0]}-{pm[1]}")
def compiled(request, tmp_path_factory):
    program, mode = request.param
    tmp = tmp_path_factory.mktemp(f"{Path(program).stem}-{mode}")
    first = _compile(tmp, program, mode, "a")
    again = _compile(tmp, program, mode, "b")
    return program, mode, first, again


def test_table_passes_the_independent_check(compiled):
    program, mode, (res, table, _), _ = compiled
    assert res.exit_code == 0, res.output
    check = CliRunner().invoke(main, ["verify", str(SAMPLES / program), str(table)])
    assert check.exit_code == 0, check.output
    assert check.output.startswith("verify: OK")


def test_table_rests_at_both_ends(compiled):
    program, _, (_, table, _), _ = compiled
    tab = read_csv(str(table))
    for row in (0, -1):
        assert np.all(np.abs(tab.v[row]) <= REST) and np.all(np.abs(tab.a[row]) <= REST)


def test_table_is_deterministic(compiled):
    _, _, (_, first, _), (res, again, _) = compiled
    assert res.exit_code == 0, res.output
    assert first.read_bytes() == again.read_bytes()


def test_report_agrees_with_the_table(compiled):
    program, mode, (_, table, report), _ = compiled
    tab, rep = read_csv(str(table)), json.loads(report.read_text())
    limits = load_machine(None).limits.to_limits()
    assert rep["mode"] == mode and rep["source"] == program
    assert rep["motion_time_s"] == pytest.approx(tab.t[-1], abs=tab.meta["period_s"])
    assert sum(rep["block_durations_s"].values()) == pytest.approx(rep["motion_time_s"], rel=1e-9)
    assert set(rep["block_durations_s"]) >= {str(n) for n in np.unique(tab.line)}
    computed = limits.ratios(tab.v, tab.a, tab.j)
    for q in ("v", "a", "j"):
        np.testing.assert_allclose(rep["max_ratio"][q], computed[q], rtol=1e-12)
        assert max(rep["max_ratio"][q]) <= 1.0 + 1e-9
    assert rep["limits"] == limits.to_json()
    assert all(c["ok"] for c in rep["verify"].values())
    assert 0.0 <= rep["max_contour_error_ratio"] <= 1.0


def test_the_contract_fails_a_table_that_breaks_it(compiled, tmp_path):
    """The checks above can fail: a table stopped short of its end is refused."""
    program, _, (_, table, _), _ = compiled
    lines = table.read_text().splitlines(keepends=True)
    cut = tmp_path / "cut.csv"
    cut.write_text("".join(lines[: len(lines) - 200]))
    check = CliRunner().invoke(main, ["verify", str(SAMPLES / program), str(cut)])
    assert check.exit_code == 1 and "FAILED" in check.output


def test_grid_mode_tables_are_refused(tmp_path):
    res, table, _ = _compile(tmp_path, "star.ngc", "grid", "grid")
    assert res.exit_code == 1 and not table.exists()
    assert "failed the dense check" in res.output
