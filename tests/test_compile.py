"""`gcodetraj compile` and `verify` end to end on the shipped samples, and every bad-input case."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from gcodetraj.cli import main
from gcodetraj.emit.table_csv import read_csv, write_csv

SAMPLES = Path(__file__).resolve().parents[1] / "samples"
LIMITS = ["--vmax", "80", "--amax", "500", "--jmax", "10000"]


def run(*args):
    return CliRunner().invoke(main, [str(a) for a in args], catch_exceptions=False)


@pytest.fixture(scope="module")
def compiled(tmp_path_factory):
    """Tables of both samples (they have arcs) at 0.2, 0.01 and 0.001 mm, with their reports."""
    out = {}
    tmp = tmp_path_factory.mktemp("tables")
    for name in ("tut", "pocket"):
        for tol in (0.2, 0.01, 0.001):
            table = tmp / f"{name}-{tol}.csv"
            report = tmp / f"{name}-{tol}.json"
            res = run("compile", SAMPLES / f"{name}.ngc", "-o", table, "--tol", tol, "--report", report, *LIMITS)
            assert res.exit_code == 0, res.output
            out[name, tol] = (table, json.loads(report.read_text()))
    return out


@pytest.mark.parametrize("name", ["tut", "pocket"])
@pytest.mark.parametrize("tol", [0.2, 0.01, 0.001])
def test_sample_tables_pass_verify(compiled, name, tol):
    table, report = compiled[name, tol]
    res = run("verify", SAMPLES / f"{name}.ngc", table, "--tol", tol, *LIMITS)
    assert res.exit_code == 0, res.output
    assert report["max_contour_error_ratio"] <= 1.0
    assert max(max(report["max_ratio"][q]) for q in "vaj") <= 1.0


@pytest.mark.parametrize("name", ["tut", "pocket"])
def test_looser_tolerance_is_faster(compiled, name):
    assert compiled[name, 0.2][1]["motion_time_s"] < compiled[name, 0.001][1]["motion_time_s"]


def test_motion_time_guard(compiled):
    """Regression guard, not a timing test: measured 6.58 s (pocket) and 3.96 s (tut) at 0.2 mm,
    7.16 s and 4.45 s before piece 1's duration was tightened."""
    assert compiled["pocket", 0.2][1]["motion_time_s"] < 6.8
    assert compiled["tut", 0.2][1]["motion_time_s"] < 4.15


def test_table_contract(compiled):
    table, report = compiled["pocket", 0.2]
    text = table.read_text().splitlines()
    head = [line for line in text if line.startswith("#")]
    keys = {line[2:].split(":")[0] for line in head}
    assert {"format", "units", "period_s", "source", "motion_time_s"} <= keys
    assert "# format: gcodetraj-setpoints-1" in head
    assert text[len(head)] == "t,x,y,z,vx,vy,vz,ax,ay,az,jx,jy,jz,line"
    tab = read_csv(str(table))
    assert tab.t[0] == 0.0 and tab.t[-1] == pytest.approx(report["motion_time_s"], abs=1e-12)
    assert np.allclose(np.diff(tab.t)[:-1], 0.001)


def test_output_is_deterministic(tmp_path):
    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    for out in (a, b):
        assert run("compile", SAMPLES / "tut.ngc", "-o", out, *LIMITS).exit_code == 0
    assert a.read_bytes() == b.read_bytes()


def test_default_output_beside_program(tmp_path):
    prog = tmp_path / "part.nc"
    prog.write_text("G21 G90\nG1 X10 F600\nM2\n")
    assert run("compile", prog).exit_code == 0
    assert (tmp_path / "part.csv").exists()


def test_stdout_output():
    res = run("compile", SAMPLES / "pocket.ngc", "-o", "-", *LIMITS)
    assert res.exit_code == 0
    assert "t,x,y,z,vx,vy,vz,ax,ay,az,jx,jy,jz,line" in res.stdout


def _broken(compiled, tmp_path, how):
    table, _ = compiled["pocket", 0.2]
    tab = read_csv(str(table))
    p, v = tab.p.copy(), tab.v.copy()
    t = tab.t.copy()
    mid = len(t) // 2
    if how == "velocity spike":
        v[mid, 0] += 200.0  # beyond vmax, and inconsistent with the positions
    elif how == "shifted path":
        p[mid:mid + 200, 1] += 0.5
    elif how == "skipped stretch":
        keep = np.r_[0:mid, mid + 300:len(t)]
        p, v = p[keep], v[keep]
        t = t[: len(keep)]
        tab = type(tab)(t, p, v, tab.a[keep], tab.j[keep], tab.line[keep], tab.meta)
        out = tmp_path / "broken.csv"
        write_csv(tab, str(out))
        return out
    tab = type(tab)(t, p, v, tab.a, tab.j, tab.line, tab.meta)
    out = tmp_path / "broken.csv"
    write_csv(tab, str(out))
    return out


# Each tampering must be caught by the check that owns it (and the untouched table passes).
@pytest.mark.parametrize("how, check", [("velocity spike", "v-column"), ("shifted path", "contour"),
                                        ("skipped stretch", "coverage")])
def test_broken_tables_fail_verify(compiled, tmp_path, how, check):
    table, _ = compiled["pocket", 0.2]
    assert run("verify", SAMPLES / "pocket.ngc", table, "--tol", 0.2, *LIMITS).exit_code == 0
    res = run("verify", SAMPLES / "pocket.ngc", _broken(compiled, tmp_path, how), "--tol", 0.2, *LIMITS)
    assert res.exit_code == 1, res.output
    assert "verify: FAILED" in res.output
    assert re.search(rf"^  FAIL {re.escape(check)}\b", res.output, re.M), res.output


BAD_LIMITS = [
    (["--vmax", "0"], "vmax[x] = 0"),
    (["--amax", "-5"], "amax[x] = -5"),
    (["--jmax", "10000,nan,10000"], "jmax[y] = nan"),
    (["--vmax", "80,80,inf"], "vmax[z] = inf"),
    (["--period", "1e-7"], "period = 1e-07"),
    (["--period", "0.5"], "period = 0.5"),
    (["--tol", "1e-9"], "below what the numbers can resolve"),
    (["--tol", "-1"], "tolerance = -1"),
]


@pytest.mark.parametrize("flags,message", BAD_LIMITS)
def test_bad_limits_are_clean_errors(tmp_path, flags, message):
    out = tmp_path / "t.csv"
    res = run("compile", SAMPLES / "pocket.ngc", "-o", out, *flags)
    assert res.exit_code == 2, res.output  # a bad flag value is a usage error, like a malformed one
    assert res.output.startswith("<command line>: error:")
    assert message in res.output and "expected" in res.output
    assert "Traceback" not in res.output
    assert not out.exists() and list(tmp_path.iterdir()) == []


def test_bad_machine_file(tmp_path):
    machine = tmp_path / "m.toml"
    machine.write_text("[limits]\nvmax = [80, 80]\n")
    res = run("compile", SAMPLES / "pocket.ngc", "--machine", machine, "-o", tmp_path / "t.csv")
    assert res.exit_code == 1 and "vmax needs 1 or 3 values" in res.output
    machine.write_text("[limits\n")
    res = run("compile", SAMPLES / "pocket.ngc", "--machine", machine, "-o", tmp_path / "t.csv")
    assert res.exit_code == 1 and "not valid TOML" in res.output
    machine.write_text("[limits]\nspeed = 3\n")
    res = run("compile", SAMPLES / "pocket.ngc", "--machine", machine, "-o", tmp_path / "t.csv")
    assert res.exit_code == 1 and "speed" in res.output
    assert not (tmp_path / "t.csv").exists()


def test_program_error_points_at_line_and_column(tmp_path):
    prog = tmp_path / "bad.nc"
    prog.write_text("G21 G90\nG1 X10 F600\nG1 X Y3\nM2\n")
    out = tmp_path / "bad.csv"
    res = run("compile", prog, "-o", out)
    assert res.exit_code == 1
    assert f"{prog}:3:" in res.output and "error:" in res.output
    assert not out.exists()


def test_usage_error_exit_code():
    assert run("compile", SAMPLES / "pocket.ngc", "--vmax", "fast").exit_code == 2


def test_exact_mode_keeps_the_path(tmp_path):
    out = tmp_path / "exact.csv"
    res = run("compile", SAMPLES / "tut.ngc", "-o", out, "--mode", "exact", *LIMITS)
    assert res.exit_code == 0, res.output
    res = run("verify", SAMPLES / "tut.ngc", out, "--tol", "1e-6", *LIMITS)
    assert res.exit_code == 0, res.output
    coupled = tmp_path / "coupled.csv"
    assert run("compile", SAMPLES / "tut.ngc", "-o", coupled, "--tol", "0.2", *LIMITS).exit_code == 0
    # the reshaped table leaves the path by more than 1e-6 mm, so the same check fails it
    assert run("verify", SAMPLES / "tut.ngc", coupled, "--tol", "1e-6", *LIMITS).exit_code == 1


def test_moves_shorter_than_a_servo_step_are_covered(tmp_path):
    """Tiny moves own no table row; coverage must still find them between their neighbours."""
    prog = tmp_path / "tiny.nc"
    tiny = "\n".join(f"G1 X{10 + 0.002 * i:.3f} Y{0.001 * (i % 2):.3f}" for i in range(1, 40))
    prog.write_text(f"G21 G90\nG1 X10 F3000\n{tiny}\nG1 X20 Y0\nG1 Y5\nM2\n")
    out = tmp_path / "tiny.csv"
    res = run("compile", prog, "-o", out, "--tol", "0.01", *LIMITS)
    assert res.exit_code == 0, res.output
    assert run("verify", prog, out, "--tol", "0.01", *LIMITS).exit_code == 0


def test_rapid_hop_near_later_strokes_is_in_order(tmp_path):
    """A retract's wide rapid band may reach strokes cut later; that is not a backtrack."""
    prog = tmp_path / "hop.nc"
    prog.write_text("G21 G90\nG1 Z-0.01 F600\nG1 X1\nG0 Z0.1\nG0 X1.02\nG1 Z-0.01 F600\n"
                    "G1 Y0.3\nG1 X0.5\nG1 Y0.05\nG1 X0.1\nM2\n")
    out = tmp_path / "hop.csv"
    res = run("compile", prog, "-o", out, "--tol", "0.01", *LIMITS)
    assert res.exit_code == 0, res.output
    assert run("verify", prog, out, "--tol", "0.01", *LIMITS).exit_code == 0


def test_minutes_long_pieces_keep_their_joins(tmp_path):
    """An arc at F1 (LinuxCNC's good-arc tests): pieces of minutes. The join rows were scaled by
    the limits, so the solver's 1e-7 tolerance on them was an acceleration error that moved the
    next piece's start points by a·T² ~ mm, past the feed cap: the compile failed."""
    prog = tmp_path / "slow.ngc"
    prog.write_text("G21 G90 G17\nG0 X0 Y0 Z0\nF1\nG2 X2.8252 Y11.5421 I25 J0\nM2\n")
    out = tmp_path / "slow.npz"
    result = run("compile", prog, "-o", out, "--period", "0.01", "-q")
    assert result.exit_code == 0, result.output
    assert out.exists()


def test_npz_output_name_picks_the_npz_format(tmp_path):
    """-o part.npz without --format wrote CSV text into part.npz, which verify then could not read."""
    from gcodetraj.emit.table_npz import read_npz

    out = tmp_path / "tut.npz"
    assert run("compile", SAMPLES / "tut.ngc", "-o", out, "--tol", "0.2", "-q").exit_code == 0
    assert len(read_npz(out)) > 1000
    assert run("verify", SAMPLES / "tut.ngc", out).exit_code == 0
    csv = tmp_path / "tut.table"
    assert run("compile", SAMPLES / "tut.ngc", "-o", csv, "--tol", "0.2", "-q").exit_code == 0
    assert csv.read_text().startswith("# format: gcodetraj-setpoints-1")


def test_summary_names_the_worst_block_with_its_own_tolerance(tmp_path):
    """The worst contour ratio is reported with its own error, line and tolerance: at --tol 0.01
    the largest error in mm sits on a G0 (0.5 mm band) and must not be printed as the feed's."""
    prog = tmp_path / "p.ngc"
    prog.write_text("G21 G90\nG0 X10 Y0\nG0 X10 Y10\nG1 X20 Y10 F3000\nG1 X20 Y20\nG1 X10 Y20\nM2\n")
    res = run("compile", prog, "-o", tmp_path / "p.csv", "--tol", "0.01", "--report", tmp_path / "p.json")
    assert res.exit_code == 0, res.output
    m = re.search(r"worst contour error ([\d.e-]+) mm at line (\d+) \(([\d.]+) of its ([\d.]+) mm tolerance\)",
                  res.output)
    assert m, res.output
    error, line, ratio, tol = float(m[1]), int(m[2]), float(m[3]), float(m[4])
    report = json.loads((tmp_path / "p.json").read_text())
    assert report["max_contour_error_mm"] > 0.01  # the rapid's corner, inside its own 0.5 mm band
    assert error <= tol and error == pytest.approx(ratio * tol, rel=2e-3, abs=1e-4)
    assert report["worst_contour"]["line"] == line
    assert tol == (0.5 if line in (2, 3) else 0.01)


@pytest.fixture(scope="module")
def cnc_samples(tmp_path_factory):
    """The drilling (canned cycles, tool table), O-word loop and compensated contour (G41 D2)
    samples, compiled."""
    tmp = tmp_path_factory.mktemp("cnc")
    out = {}
    tools = ["--tool-table", SAMPLES / "tools.tbl"]
    for name, extra in (("drill", tools), ("oloop", []), ("contour", tools)):
        table = tmp / f"{name}.csv"
        res = run("compile", SAMPLES / f"{name}.ngc", "-o", table, "-q", *LIMITS, *extra)
        assert res.exit_code == 0, res.output
        out[name] = (table, extra)
    return out


@pytest.mark.parametrize("name", ["drill", "oloop", "contour"])
def test_cycle_and_loop_samples_pass_verify(cnc_samples, name):
    table, extra = cnc_samples[name]
    res = run("verify", SAMPLES / f"{name}.ngc", table, *LIMITS, *extra)
    assert res.exit_code == 0, res.output


def test_drill_table_fails_against_the_program_without_its_tool_lengths(cnc_samples, tmp_path):
    """verify reads the program with the tool table the table's header records; without that
    record (and no --tool-table) the tool lengths are gone and the table fails."""
    table, _ = cnc_samples["drill"]
    assert run("verify", SAMPLES / "drill.ngc", table, *LIMITS).exit_code == 0
    unrecorded = tmp_path / "drill.csv"
    unrecorded.write_text("".join(line for line in table.read_text().splitlines(True)
                                  if not line.startswith("# tool_table:")))
    res = run("verify", SAMPLES / "drill.ngc", unrecorded, *LIMITS)
    assert res.exit_code == 1 and "FAILED" in res.output


def test_a_loop_pass_played_twice_fails_verify(cnc_samples, tmp_path):
    """Lines repeat in a loop program; a table that runs one stretch again is still caught."""
    table, _ = cnc_samples["oloop"]
    tab = read_csv(str(table))
    n = len(tab.t)
    keep = np.r_[0:n // 2, n // 4:n // 2, n // 2:n][:n]
    broken = type(tab)(tab.t, tab.p[keep], tab.v[keep], tab.a[keep], tab.j[keep], tab.line[keep],
                       tab.meta)
    out = tmp_path / "broken.csv"
    write_csv(broken, str(out))
    res = run("verify", SAMPLES / "oloop.ngc", out, *LIMITS)
    assert res.exit_code == 1, res.output


# Found by fuzzing (random lines, arcs, splines and rapids): the path doubles back on itself
# within its tolerance (0.3 mm arcs at 0.2 mm, 0.5 mm for the rapids), and the coupled table
# failed its order check (0.85 mm of backtracking on line 4).
DOUBLING_BACK = """G21 G90 G17
G0 X0 Y0
F300
G0 X4.0450 Y17.1684
G2 X4.210354 Y16.645840 I-0.141365 J-0.332165
G2 X4.195501 Y16.752577 I0.326602 J0.099852
G5 X4.2076 Y16.7898 I0.0031 J0.0209 P0.0185 Q-0.0166
G0 X4.2402 Y16.7521 Z-0.508
G2 X3.599138 Y16.261296 I-0.409140 J-0.129629
G1 X-5.9752 Y26.0359
G3 X-5.537899 Y25.681963 Z2.017 I0.263380 J-0.121722
G2 X-4.304411 Y27.980092 Z-0.077 I2.373213 J0.206304
M2
"""


def test_a_coupled_table_that_fails_its_check_is_planned_in_exact_mode(tmp_path):
    prog, out = tmp_path / "back.ngc", tmp_path / "back.csv"
    prog.write_text(DOUBLING_BACK)
    res = CliRunner().invoke(main, ["compile", str(prog), "--tol", "0.2", "--vmax", "24", "--amax", "150",
                                    "--jmax", "3000", "-o", str(out), "--report", str(tmp_path / "r.json")])
    assert res.exit_code == 0, res.output
    assert "warning: the coupled plan failed the dense check (order:" in res.output
    assert "planned in exact mode instead" in res.output
    assert json.loads((tmp_path / "r.json").read_text())["mode"] == "exact" and "# mode: exact" in out.read_text()
    check = CliRunner().invoke(main, ["verify", str(prog), str(out)])
    assert check.exit_code == 0, check.output


def test_the_exact_fallback_fails_where_its_own_table_fails(tmp_path, monkeypatch):
    """Where the exact plan fails the check too, its error is raised, and no table is left."""
    from gcodetraj import verify

    monkeypatch.setattr(verify.DenseCheck, "result", lambda self: verify.VerifyResult(
        [verify.Check("contour", False, 2.0, "row 7")]))
    prog, out = tmp_path / "back.ngc", tmp_path / "back.csv"
    prog.write_text(DOUBLING_BACK)
    res = CliRunner().invoke(main, ["compile", str(prog), "--tol", "0.2", "-o", str(out)])
    assert res.exit_code == 1 and "planned in exact mode instead" in res.output
    assert "failed the dense check, nothing was written" in res.output and not out.exists()
