"""One table of exit codes for every command: 2 for anything wrong on the command line, 1 for
bad input files and failed checks (README, "Exit codes")."""

from __future__ import annotations

from pathlib import Path

import pytest
from click.testing import CliRunner

from gcodetraj.cli import main

SAMPLES = Path(__file__).resolve().parents[1] / "samples"
POCKET, TUT, CATCH, STAR = (str(SAMPLES / n) for n in ("pocket.ngc", "tut.ngc", "catch.toml", "star.ngc"))

USAGE = [
    ["compile", POCKET, "--vmax", "-80"],
    ["compile", POCKET, "--vmax", "80,80"],
    ["compile", POCKET, "--format", "npz", "-o", "-"],
    ["compile", POCKET, "--period", "1"],
    ["compile", POCKET, "--tol", "0"],
    ["compile", POCKET, "--spans", "2", "--mode", "exact"],
    ["compile", POCKET, "--mode", "fast"],
    ["compile", POCKET, "--columns", "x,q", "--format", "halstreamer"],
    ["verify", POCKET, POCKET, "--amax", "0"],
    ["plot", POCKET, POCKET, "--jmax", "nan"],
    ["pareto", STAR, "--tol", "-1"],
    ["pareto", STAR, "--omega", "2"],
    ["catch", CATCH, "--period", "1"],
    ["check", POCKET, "--start", "1,2"],
    ["compile"],
]


@pytest.mark.parametrize("args", USAGE, ids=[" ".join(Path(a).name for a in args) for args in USAGE])
def test_a_bad_command_line_is_exit_2_and_writes_nothing(tmp_path, args):
    if args[0] == "compile" and "-o" not in args:
        args = [*args, "-o", str(tmp_path / "t.csv")]  # were the flag taken, the table would land here
    res = CliRunner().invoke(main, args)
    assert res.exit_code == 2, res.output
    assert "Traceback" not in res.output and not list(tmp_path.iterdir())


def test_bad_input_files_and_failed_checks_are_exit_1(tmp_path):
    bad = tmp_path / "bad.ngc"
    bad.write_text("G1 X10 F600\nG2 X20\n")
    machine = tmp_path / "m.toml"
    machine.write_text('[limits]\namax = "555"\n')
    assert CliRunner().invoke(main, ["check", str(bad)]).exit_code == 1
    assert CliRunner().invoke(main, ["compile", POCKET, "--machine", str(machine), "-o", str(tmp_path / "t.csv")]).exit_code == 1
    assert CliRunner().invoke(main, ["verify", TUT, POCKET]).exit_code == 1  # not a table
