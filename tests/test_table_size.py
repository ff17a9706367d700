"""compile refuses a table larger than [planner] max_rows before it builds it (memory)."""

from __future__ import annotations

from click.testing import CliRunner

from gcodetraj.cli import main

PROGRAM = "G21 G90 G17\nG0 X0 Y0 Z0\nG1 X1 F60\nG1 X2 F600\nM2\n"  # line 3 takes about 1 s


def _compile(tmp_path, max_rows: int):
    prog = tmp_path / "slow.ngc"
    prog.write_text(PROGRAM)
    machine = tmp_path / "m.toml"
    machine.write_text(f"[planner]\nmax_rows = {max_rows}\n")
    out = tmp_path / "slow.csv"
    result = CliRunner().invoke(main, ["compile", str(prog), "--machine", str(machine), "-o", str(out), "-q"])
    return result, out


def test_table_over_max_rows_is_refused_with_the_slow_line(tmp_path):
    result, out = _compile(tmp_path, 500)
    assert result.exit_code == 1
    assert "slow.ngc:3:1: error: the table would have" in result.output
    assert "more than [planner] max_rows = 500" in result.output and "line 3 alone takes" in result.output
    assert "Traceback" not in result.output
    assert not out.exists()


def test_table_under_max_rows_is_written(tmp_path):
    result, out = _compile(tmp_path, 5000)
    assert result.exit_code == 0, result.output
    assert out.exists()
