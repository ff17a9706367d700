"""`--format halstreamer`: LinuxCNC halstreamer input that reads back to the table."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from gcodetraj.cli import main
from gcodetraj.emit.table_csv import read_csv

SAMPLES = Path(__file__).resolve().parents[1] / "samples"


def run(*args):
    return CliRunner().invoke(main, [str(a) for a in args], catch_exceptions=False)


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("hal")
    prog = SAMPLES / "tut.ngc"
    assert run("compile", prog, "-o", tmp / "t.csv", "-q").exit_code == 0
    assert run("compile", prog, "-o", tmp / "p.txt", "--format", "halstreamer").exit_code == 0
    res = run("compile", prog, "-o", tmp / "pv.txt", "--format", "halstreamer", "--columns", "x,y,z,vx,vy,vz")
    assert res.exit_code == 0, res.output
    return read_csv(str(tmp / "t.csv")), tmp


def test_positions_read_back_exactly(files):
    table, tmp = files
    data = np.loadtxt(tmp / "p.txt", ndmin=2)
    assert data.shape == (len(table), 3)
    assert np.array_equal(data, table.p)  # lossless: the same doubles


def test_no_header_one_line_per_sample(files):
    table, tmp = files
    text = (tmp / "p.txt").read_text()
    lines = text.split("\n")
    assert text.endswith("\n") and lines[-1] == "" and len(lines) - 1 == len(table)
    assert all(len(line.split()) == 3 for line in lines[:-1])
    assert not any(line.startswith("#") or line != line.strip() for line in lines[:-1])
    for line in lines[:50]:
        for cell in line.split():
            float(cell)  # every field is a number strtod reads


def test_velocity_columns(files):
    table, tmp = files
    data = np.loadtxt(tmp / "pv.txt", ndmin=2)
    assert data.shape == (len(table), 6)
    assert np.array_equal(data[:, :3], table.p) and np.array_equal(data[:, 3:], table.v)


def test_deterministic(files, tmp_path):
    _, tmp = files
    assert run("compile", SAMPLES / "tut.ngc", "-o", tmp_path / "again.txt", "--format", "halstreamer").exit_code == 0
    assert (tmp_path / "again.txt").read_bytes() == (tmp / "p.txt").read_bytes()


def test_default_name_beside_program(tmp_path):
    prog = tmp_path / "part.nc"
    prog.write_text("G21 G90\nG1 X10 F600\nM2\n")
    assert run("compile", prog, "--format", "halstreamer").exit_code == 0
    data = np.loadtxt(tmp_path / "part.txt", ndmin=2)
    assert data.shape[1] == 3 and data[0, 0] == 0 and data[-1, 0] == 10


@pytest.mark.parametrize("args,message", [
    (["--format", "halstreamer", "--columns", "x,q"], "unknown column"),
    (["--format", "halstreamer", "--columns", "x,x"], "twice"),
    (["--columns", "x,y"], "--columns goes with --format halstreamer"),
])
def test_bad_columns_are_usage_errors(tmp_path, args, message):
    res = run("compile", SAMPLES / "tut.ngc", "-o", tmp_path / "x.txt", *args)
    assert res.exit_code == 2 and message in res.output
    assert list(tmp_path.iterdir()) == []
