"""`gcodetraj plot`: non-empty, sane PNG/SVG figures; matplotlib stays out of the other commands."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from gcodetraj.cli import main

pytest.importorskip("matplotlib", reason="matplotlib (gcodetraj[plot]) is not installed")

SAMPLES = Path(__file__).resolve().parents[1] / "samples"


def run(*args):
    return CliRunner().invoke(main, [str(a) for a in args], catch_exceptions=False)


@pytest.fixture(scope="module")
def table(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("plot")
    assert run("compile", SAMPLES / "pocket.ngc", "-o", tmp / "pocket.csv", "-q").exit_code == 0
    return tmp / "pocket.csv"


def test_png_figures(table, tmp_path):
    import matplotlib.image as mpimg

    res = run("plot", SAMPLES / "pocket.ngc", table, "-o", tmp_path)
    assert res.exit_code == 0, res.output
    files = sorted(tmp_path.iterdir())
    assert [f.name for f in files] == ["pocket-motion.png", "pocket-path.png"]
    for f in files:
        assert f.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        img = mpimg.imread(f)
        h, w = img.shape[:2]
        assert 600 <= w <= 3000 and 500 <= h <= 3000
        colours = np.unique(img.reshape(-1, img.shape[2]).round(2), axis=0)
        assert len(colours) > 20  # lines, text, band: not a blank canvas
        assert (img[..., :3] < 0.5).mean() > 0.002  # some dark ink (axes, text, path)


def test_svg_figures(table, tmp_path):
    res = run("plot", SAMPLES / "pocket.ngc", table, "-o", tmp_path, "--format", "svg")
    assert res.exit_code == 0, res.output
    for name in ("pocket-path.svg", "pocket-motion.svg"):
        text = (tmp_path / name).read_text()
        assert text.lstrip().startswith("<?xml") and "<svg" in text and len(text) > 20000
        assert "<path" in text


def test_bad_table_is_a_clean_error(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("nonsense\n")
    res = run("plot", SAMPLES / "pocket.ngc", bad, "-o", tmp_path / "out")
    assert res.exit_code == 1 and f"{bad}" in res.output and "error:" in res.output
    assert "Traceback" not in res.output


@pytest.fixture(scope="module")
def joints(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("catch")
    assert run("catch", SAMPLES / "catch.toml", "-o", tmp / "catch.csv").exit_code == 0
    return tmp / "catch.csv"


def test_catch_png_figures(joints, tmp_path):
    import matplotlib.image as mpimg

    res = run("plot", SAMPLES / "catch.toml", joints, "-o", tmp_path)
    assert res.exit_code == 0, res.output
    files = sorted(tmp_path.iterdir())
    assert [f.name for f in files] == ["catch-arm.png", "catch-joints.png"]
    for f in files:
        assert f.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        img = mpimg.imread(f)
        h, w = img.shape[:2]
        assert 600 <= w <= 3000 and 500 <= h <= 3000
        colours = np.unique(img.reshape(-1, img.shape[2]).round(2), axis=0)
        assert len(colours) > 20  # joints, limits, arm poses, text: not a blank canvas
        assert (img[..., :3] < 0.5).mean() > 0.002


def test_catch_svg_figures(joints, tmp_path):
    res = run("plot", SAMPLES / "catch.toml", joints, "-o", tmp_path, "--format", "svg")
    assert res.exit_code == 0, res.output
    for name in ("catch-joints.svg", "catch-arm.svg"):
        text = (tmp_path / name).read_text()
        assert text.lstrip().startswith("<?xml") and "<svg" in text and len(text) > 20000
        assert "<path" in text


def _clean_error(res, where):
    assert res.exit_code == 1, res.output
    assert "error:" in res.output and str(where) in res.output
    assert "Traceback" not in res.output and "internal error" not in res.output


def test_catch_spec_with_a_setpoint_table_is_a_clean_error(table, tmp_path):
    res = run("plot", SAMPLES / "catch.toml", table, "-o", tmp_path / "out")
    _clean_error(res, table)
    assert "gcodetraj-joints-1" in res.output and not (tmp_path / "out").exists()


def test_joint_table_with_a_program_is_a_clean_error(joints, tmp_path):
    res = run("plot", SAMPLES / "pocket.ngc", joints, "-o", tmp_path / "out")
    _clean_error(res, joints)
    assert "catch spec" in res.output


def test_joint_table_of_another_spec_is_a_clean_error(joints, tmp_path):
    other = tmp_path / "other.toml"
    text = (SAMPLES / "catch.toml").read_text()
    other.write_text(text.replace("time = 0.3 ", "time = 0.35"))
    _clean_error(run("plot", other, joints, "-o", tmp_path / "out"), joints)
    other.write_text(text.replace("links = [0.20,", "links = [0.25,"))
    _clean_error(run("plot", other, joints, "-o", tmp_path / "out"), joints)


def test_unreadable_catch_inputs_are_clean_errors(joints, tmp_path):
    missing = tmp_path / "missing.csv"
    _clean_error(run("plot", SAMPLES / "catch.toml", missing, "-o", tmp_path), missing)
    _clean_error(run("plot", tmp_path / "missing.toml", joints, "-o", tmp_path), tmp_path / "missing.toml")
    bad = tmp_path / "bad.csv"
    lines = joints.read_text().splitlines()
    bad.write_text("\n".join(lines[:9] + ["0,1,2"] + lines[10:20]) + "\n")
    res = run("plot", SAMPLES / "catch.toml", bad, "-o", tmp_path)
    _clean_error(res, f"{bad}:10:1")


def test_other_commands_never_import_matplotlib(tmp_path):
    code = (
        "import sys\n"
        "from click.testing import CliRunner\n"
        "from gcodetraj.cli import main\n"
        f"p = {str(SAMPLES / 'tut.ngc')!r}\n"
        f"s = {str(SAMPLES / 'catch.toml')!r}\n"
        f"for args in (['check', p], ['parse', p], ['compile', p, '-o', {str(tmp_path / 't.csv')!r}],\n"
        f"             ['catch', s, '-o', {str(tmp_path / 'c.csv')!r}]):\n"
        "    assert CliRunner().invoke(main, args).exit_code == 0, args\n"
        "bad = [m for m in sys.modules if m.startswith(('matplotlib', 'dask', 'distributed'))]\n"
        "assert not bad, bad\n"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120,
                         cwd=SAMPLES.parent)
    assert res.returncode == 0, res.stderr
