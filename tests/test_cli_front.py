"""`gcodetraj check` and `gcodetraj parse`: every error with file:line:col, JSONL records, no tracebacks."""

from __future__ import annotations

import json
import random
from pathlib import Path

import pytest
from click.testing import CliRunner

from gcodetraj.cli import main

SAMPLES = Path(__file__).resolve().parents[1] / "samples"


def run(*args):
    return CliRunner().invoke(main, [str(a) for a in args], catch_exceptions=False)


def test_check_clean_program():
    res = run("check", SAMPLES / "tut.ngc")
    assert res.exit_code == 0 and "ok" in res.output


def test_check_reports_every_error(tmp_path):
    prog = tmp_path / "bad.nc"
    prog.write_text("G21\nG1 X10 F100\nG2 X Y3\nG1 X5 Q\nG3 X1 Y1 R0.1\nG1 X[1/0]\n")
    res = run("check", prog)
    assert res.exit_code == 1
    for where in (":3:6: error:", ":4:8: error:", ":5:1: error:", ":6:7: error:"):
        assert f"{prog}{where}" in res.output
    assert "Arc radius too small to reach end point" in res.output
    assert "Traceback" not in res.output


@pytest.mark.parametrize("content", [b"\x00\x01\x02binary", b"G1 X\xff\xfe F100\n", b"G1 X" + b"9" * 400 + b"\n",
                                     b"(unclosed comment\n", b"o100 sub\nG1 X1 F1\n"])
def test_bad_bytes_are_clean_errors(tmp_path, content):
    prog = tmp_path / "junk.nc"
    prog.write_bytes(content)
    res = run("check", prog)
    assert res.exit_code == 1
    assert "error:" in res.output and "Traceback" not in res.output


def test_polar_and_exists_errors_name_their_place(tmp_path):
    prog = tmp_path / "polar.nc"
    prog.write_text("G1 F100 X1 @1\nG91 G0 @1\nG0 X EXISTS[##99999]\nM2\n")
    res = run("check", prog)
    assert res.exit_code == 1 and "Traceback" not in res.output
    for where in ("polar.nc:1:9: error: Cannot specify both polar coordinate and X word",
                  "polar.nc:2:8: error: Incremental motion with polar coordinates is indeterminate",
                  "polar.nc:3:14: error: a parameter number must be an integer from 1 to 5601"):
        assert where in res.output, res.output


def test_missing_file_is_a_clean_error(tmp_path):
    res = run("check", tmp_path / "nope.nc")
    assert res.exit_code == 1 and "nope.nc" in res.output and "error:" in res.output


def test_parse_jsonl_records():
    res = run("parse", SAMPLES / "tut.ngc", "--format", "jsonl")
    assert res.exit_code == 0
    recs = [json.loads(line) for line in res.output.splitlines()]
    kinds = [r["kind"] for r in recs if r["kind"] in ("rapid", "line", "arc", "spline")]
    assert kinds.count("arc") == 3 and kinds.count("spline") == 2 and kinds.count("line") == 6
    arc = next(r for r in recs if r["kind"] == "arc")
    assert set(arc) >= {"line", "start", "end", "center", "normal", "sweep"}
    assert arc["normal"] == [0.0, 0.0, 1.0]
    spline = next(r for r in recs if r["kind"] == "spline")
    assert len(spline["control_points"]) == 4
    for a, b in zip(recs, recs[1:]):
        if "end" in a and "start" in b:
            assert a["end"] == pytest.approx(b["start"], abs=1e-9)


def test_parse_start_option():
    res = run("parse", SAMPLES / "pocket.ngc", "--start", "1,2,3")
    first = json.loads(res.output.splitlines()[0])
    assert first["start"] == [1.0, 2.0, 3.0]


def test_seeded_mutations_of_corpus_like_programs_never_crash(tmp_path):
    """Random byte edits of the samples only ever give exit 0 or a clean error (exit 1)."""
    rng = random.Random(1234)
    sources = [(SAMPLES / n).read_bytes() for n in ("tut.ngc", "pocket.ngc")]
    prog = tmp_path / "m.nc"
    for i in range(60):
        data = bytearray(rng.choice(sources))
        for _ in range(rng.randint(1, 6)):
            pos = rng.randrange(len(data))
            op = rng.random()
            if op < 0.4:
                data[pos] = rng.randrange(256)
            elif op < 0.7:
                del data[pos]
            else:
                data.insert(pos, rng.choice(b"GXYZIJKRFPQ0123456789.-[]#()= \n"))
        prog.write_bytes(bytes(data))
        res = run("check", prog)
        assert res.exit_code in (0, 1), res.output
        assert "Traceback" not in res.output and "internal error" not in res.output, (i, bytes(data))


def test_a_windows_cam_comment_is_read_with_one_warning(tmp_path):
    """"(Fräser Ø6)" saved in Windows-1252: the program runs; one warning names the place."""
    prog = tmp_path / "cam.nc"
    prog.write_bytes(b"G21 G90 (Fr\xe4ser \xd86)\nG1 X10 F600 (Fr\xe4ser)\nG1 Y10\nM2\n")
    res = CliRunner().invoke(main, ["check", str(prog)])
    assert res.exit_code == 0, res.output
    assert res.output.count("warning:") == 1
    assert f"{prog}:1:12: warning: not UTF-8 (byte 0xe4): read as Windows-1252" in res.output
    assert f"{prog}: ok, 2 motion segments" in res.output


def test_top_level_help_lists_every_command_whole():
    """Each command's line in --help is a whole sentence (click cuts a long first sentence mid-word)."""
    res = run("--help")
    listing = res.output.split("Commands:\n", 1)[1]
    lines = [ln for ln in listing.splitlines() if ln.strip()]
    names = {ln.split()[0] for ln in lines}
    assert names >= {"catch", "check", "compile", "pareto", "parse", "plot", "verify"}
    for ln in lines:
        assert ln.rstrip().endswith(".") and "..." not in ln, ln


@pytest.mark.parametrize("head", ["O1000\n", "%\nO1000 (PART 7)\n", "O0042\n"])
def test_a_leading_program_number_is_accepted(tmp_path, head):
    """Fanuc-style CAM output starts with a bare program number: it names the program, no more."""
    prog = tmp_path / "fanuc.nc"
    prog.write_text(head + "G21 G90\nG1 X10 F600\nM30\n" + ("%\n" if head.startswith("%") else ""))
    res = run("check", prog)
    assert res.exit_code == 0, res.output
    assert "1 motion segments" in res.output
