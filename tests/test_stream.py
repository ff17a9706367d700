"""Compiles of any length: the table is sampled, checked and written in chunks (issue 12), and
the output path is handled as a user expects (issue 11: devices, FIFOs, links, folders)."""

from __future__ import annotations

import errno
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from gcodetraj.api import compile_program, compile_to, write_outputs
from gcodetraj.cli import main
from gcodetraj.config import load_machine
from gcodetraj.emit import stream
from gcodetraj.emit.sample import sample_chunks
from gcodetraj.emit.table_csv import COLUMNS, write_csv
from gcodetraj.errors import GcodetrajError
from gcodetraj.verify import DenseCheck, verify_table

REPO = Path(__file__).resolve().parents[1]
# a corner at line 3 -> 4, a dwell at line 5, a tool change at line 7
PROGRAM = "G21 G90 G17\nG0 X0 Y0 Z0\nG1 X4 F3000\nG1 Y3\nG4 P0.05\nG1 X0 Y0\nT2 M6\nG1 X2\nM2\n"


@pytest.fixture(scope="module")
def planned(tmp_path_factory):
    path = tmp_path_factory.mktemp("prog") / "part.ngc"
    path.write_text(PROGRAM)
    config = load_machine(None)
    return path, config, compile_program(str(path), config)


def _feed(result, config, cuts):
    """The dense check of the table fed in pieces cut at the given rows."""
    t = result.table
    check = DenseCheck(result.program, config.limits.to_limits(), config.planner.tolerance_for, config.planner.period)
    edges = [0, *cuts, len(t)]
    for lo, hi in zip(edges, edges[1:]):
        check.feed(t.t[lo:hi], t.p[lo:hi], t.v[lo:hi], t.a[lo:hi], t.j[lo:hi], t.line[lo:hi])
    return check.result()


def _places(table):
    """Rows at a corner (line 3 -> 4), in a dwell (line 5), inside a jerk phase (the start)."""
    corner = int(np.flatnonzero(table.line == 4)[0])
    dwell = int(np.flatnonzero(table.line == 5)[len(np.flatnonzero(table.line == 5)) // 2])
    jerk = 3
    assert np.all(np.abs(table.j[jerk - 1:jerk + 2, 0]) > 0)  # the start's jerk phase
    return corner, dwell, jerk


def test_chunk_boundaries_at_a_corner_a_dwell_and_in_a_jerk_phase(planned):
    path, config, result = planned
    whole = _feed(result, config, [])
    assert whole.ok, whole.summary()
    for place in _places(result.table):
        for cut in (place - 1, place, place + 1):
            assert _feed(result, config, [cut]).checks == whole.checks
    assert _feed(result, config, list(range(1, len(result.table), 7))).checks == whole.checks


def test_table_is_the_same_whatever_the_chunk(planned, tmp_path, monkeypatch):
    path, config, result = planned
    one = tmp_path / "one.csv"
    write_csv(result.table, one)
    for rows in _places(result.table):
        monkeypatch.setattr(stream, "CHUNK_ROWS", rows)
        out = tmp_path / f"chunks{rows}.csv"
        compile_to(str(path), config, str(out))
        assert out.read_bytes() == one.read_bytes()
        npz = tmp_path / f"chunks{rows}.npz"
        compile_to(str(path), config, str(npz), "npz")
        with np.load(npz) as z:
            assert sorted(z.files) == sorted([*COLUMNS, "format", "meta"])  # the CSV's columns
            np.testing.assert_array_equal(z["x"], result.table.p[:, 0])
            np.testing.assert_array_equal(z["t"], result.table.t)


@pytest.mark.parametrize("kind", ["position", "acceleration", "jerk-column"])
def test_violation_just_after_a_boundary_is_found(planned, kind):
    path, config, result = planned
    corner, _, _ = _places(result.table)
    table = result.table
    bad = {"position": "velocity-from-positions", "acceleration": "a-consistency", "jerk-column": "j-column"}[kind]
    for cut in (corner - 1, corner, corner + 1):
        p, a, j = table.p.copy(), table.a.copy(), table.j.copy()
        if kind == "position":
            p[cut, 0] += 0.2  # 200 mm/s for one step
        elif kind == "acceleration":
            a[cut, 0] += 50.0
        else:
            j[cut, 1] = 2 * config.limits.jmax[1]
        edited = type(table)(table.t, p, table.v, a, j, table.line, table.meta)
        whole = _feed(type(result)(result.program, None, edited, None, {}), config, [])
        split = _feed(type(result)(result.program, None, edited, None, {}), config, [cut])
        failed = {c.name for c in split.checks if not c.ok}
        assert bad in failed and split.checks == whole.checks


def test_coverage_and_order_across_a_boundary(planned):
    """Rows skipped just after a cut (a stretch of the path never driven) fail coverage."""
    path, config, result = planned
    table = result.table
    corner, _, _ = _places(table)
    keep = np.ones(len(table), bool)
    keep[corner + 1:corner + 400] = False
    t = table.t[:keep.sum()]
    cut = type(table)(t, table.p[keep], table.v[keep], table.a[keep], table.j[keep], table.line[keep], table.meta)
    fake = type(result)(result.program, None, cut, None, {})
    whole, split = _feed(fake, config, []), _feed(fake, config, [corner + 1])
    assert "coverage" in {c.name for c in split.checks if not c.ok} and split.checks == whole.checks


def test_sample_chunks_join_to_the_whole_table(planned):
    path, config, result = planned
    parts = list(sample_chunks(result.trajectory, 0.001, 97))
    np.testing.assert_array_equal(np.concatenate([c[0] for c in parts]), result.table.t)
    np.testing.assert_array_equal(np.concatenate([c[1] for c in parts]), result.table.p)


def test_row_times_print_as_k_periods(planned, tmp_path):
    path, config, result = planned
    out = tmp_path / "t.csv"
    write_csv(result.table, out)
    text = out.read_text()
    assert "\n0.009," in text and "0.009000000000000001" not in text


def test_header_records_what_verify_needs(tmp_path):
    prog = tmp_path / "fast.ngc"
    prog.write_text("G21 G90\nG1 X30 F6000\nG1 Y20\nM2\n")
    out = tmp_path / "fast.csv"
    run = CliRunner().invoke(main, ["compile", str(prog), "-o", str(out), "-q", "--vmax", "120", "--amax", "900",
                                    "--start", "1,2,3", "--tol", "0.1"])
    assert run.exit_code == 0, run.output
    head = [line for line in out.read_text().splitlines() if line.startswith("#")]
    for want in ("# vmax_mm_s: 120,120,120", "# amax_mm_s2: 900,900,900", "# jmax_mm_s3: 10000,10000,10000",
                 "# start_mm: 1,2,3", "# tolerance_mm: 0.1", "# rapid_tolerance_mm: 0.5", "# gcodetraj_version:",
                 "# machine_file: none", "# tolerance_policy:"):
        assert any(line.startswith(want) for line in head), want
    # without flags verify takes the recorded limits and start; the defaults (80 mm/s, 0,0,0) fail it
    assert CliRunner().invoke(main, ["verify", str(prog), str(out)]).exit_code == 0
    assert CliRunner().invoke(main, ["verify", str(prog), str(out), "--vmax", "80", "--start", "1,2,3"]).exit_code == 1
    assert CliRunner().invoke(main, ["verify", str(prog), str(out), "--start", "0,0,0"]).exit_code == 1


def test_dry_run_prints_sizes_and_writes_nothing(planned, tmp_path):
    path, config, _ = planned
    out = tmp_path / "dry.csv"
    run = CliRunner().invoke(main, ["compile", str(path), "-o", str(out), "--dry-run", "-q"])
    assert run.exit_code == 0, run.output
    assert "rows at 0.001 s" in run.output and "csv about" in run.output and "npz" in run.output
    assert "nothing written" in run.output and not out.exists()
    result = compile_to(str(path), config, str(out), dry_run=True)
    compile_to(str(path), config, str(out))
    assert abs(result.report["sizes"]["csv"] / out.stat().st_size - 1) < 0.05


def test_not_enough_free_space_is_refused_before_writing(planned, tmp_path, monkeypatch):
    path, config, _ = planned
    real = os.statvfs

    class Tiny:
        def __init__(self, folder):
            s = real(folder)
            self.f_frsize, self.f_bavail = s.f_frsize, 1

    monkeypatch.setattr(stream.os, "statvfs", Tiny)
    out = tmp_path / "full.csv"
    with pytest.raises(GcodetrajError, match=r"not enough free space .* needs about .* kB \(.* rows\)"):
        compile_to(str(path), config, str(out))
    assert sorted(os.listdir(tmp_path)) == []


def test_full_disk_during_the_write_is_a_clean_error(planned, tmp_path, monkeypatch):
    path, config, _ = planned
    calls = []

    def full(*args):
        calls.append(1)
        if len(calls) > 1:
            raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(stream, "CHUNK_ROWS", 100)
    monkeypatch.setattr(stream, "write_csv_rows", full)
    out = tmp_path / "full.csv"
    with pytest.raises(GcodetrajError, match="No space left on device") as err:
        compile_to(str(path), config, str(out))
    assert str(out) in str(err.value) and os.listdir(tmp_path) == []


@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="needs /dev/full")
def test_dev_full_reports_enospc_and_stays_a_device(planned):
    path, _, _ = planned
    run = subprocess.run([sys.executable, "-m", "gcodetraj", "compile", str(path), "-o", "/dev/full", "-q"],
                         capture_output=True, text=True, cwd=REPO, env={**os.environ, "PYTHONPATH": str(REPO)})
    assert run.returncode == 1 and "/dev/full: error: cannot write the file: No space left on device" in run.stderr
    assert "Traceback" not in run.stderr and os.path.exists("/dev/full") and not os.path.isfile("/dev/full")


def test_dev_null_is_written_through(planned):
    path, config, _ = planned
    compile_to(str(path), config, "/dev/null")
    assert not os.path.isfile("/dev/null")


def test_fifo_is_written_through(planned, tmp_path):
    path, config, result = planned
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    got = []
    reader = threading.Thread(target=lambda: got.append(open(fifo, "rb").read()))
    reader.start()
    compile_to(str(path), config, str(fifo))
    reader.join(30)
    one = tmp_path / "one.csv"
    write_csv(result.table, one)
    assert got == [one.read_bytes()] and fifo.is_fifo()


def test_symlink_target_is_replaced_and_the_link_kept(planned, tmp_path):
    path, config, _ = planned
    (tmp_path / "real").mkdir()
    target = tmp_path / "real" / "table.csv"
    target.write_text("old")
    link = tmp_path / "link.csv"
    link.symlink_to(target)
    compile_to(str(path), config, str(link))
    assert link.is_symlink() and target.read_text().startswith("# format: gcodetraj-setpoints-1")
    assert sorted(os.listdir(tmp_path / "real")) == ["table.csv"]


def test_directory_and_missing_folder_are_refused_before_planning(planned, tmp_path, monkeypatch):
    path, config, _ = planned
    from gcodetraj import api

    monkeypatch.setattr(api, "_plan", lambda *a, **k: pytest.fail("planned before checking the output"))
    with pytest.raises(GcodetrajError, match="is a directory"):
        compile_to(str(path), config, str(tmp_path))
    missing = tmp_path / "no" / "such" / "out.csv"
    with pytest.raises(GcodetrajError, match=f"the folder {tmp_path / 'no' / 'such'} does not exist") as err:
        compile_to(str(path), config, str(missing))
    assert str(err.value).startswith(f"{missing}: error:") and not (tmp_path / "no").exists()
    with pytest.raises(GcodetrajError, match="cannot write"):
        compile_to(str(path), config, "/proc/nope.csv")
    with pytest.raises(GcodetrajError, match="npz"):
        compile_to(str(path), config, "/dev/null", "npz")
    with pytest.raises(GcodetrajError, match="does not exist"):
        compile_to(str(path), config, str(tmp_path / "t.csv"), report_path=str(missing))


def test_missing_folder_through_the_cli_is_not_created(planned, tmp_path):
    path, _, _ = planned
    missing = tmp_path / "nonexistent" / "dir" / "out.csv"
    run = CliRunner().invoke(main, ["compile", str(path), "-o", str(missing), "-q"])
    assert run.exit_code == 1 and "does not exist" in run.output and not (tmp_path / "nonexistent").exists()


def test_closed_pipe_ends_quietly(planned):
    path, _, _ = planned
    proc = subprocess.Popen([sys.executable, "-m", "gcodetraj", "compile", str(path), "-o", "-", "-q"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, cwd=REPO,
                            env={**os.environ, "PYTHONPATH": str(REPO)})
    proc.stdout.read(100)
    proc.stdout.close()  # as `| head -c 100` does
    err = proc.stderr.read().decode()
    assert proc.wait(120) == 0 and "error" not in err.lower() and "Traceback" not in err


def _long_program(folder: Path) -> Path:
    prog = folder / "long.ngc"
    prog.write_text("G21 G90\nG1 X5 F3000\nG4 P400\nG1 X0\nM2\n")  # 400,000 rows
    return prog


@pytest.mark.parametrize("sig, code", [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_signal_during_the_write_leaves_no_file(tmp_path, sig, code):
    prog = _long_program(tmp_path)
    out = tmp_path / "long.csv"
    proc = subprocess.Popen([sys.executable, "-m", "gcodetraj", "compile", str(prog), "-o", str(out), "-q"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, cwd=REPO,
                            env={**os.environ, "PYTHONPATH": str(REPO)})
    deadline = time.monotonic() + 120
    while not any(n.endswith(".tmp") for n in os.listdir(tmp_path)):  # the table is being written
        assert proc.poll() is None and time.monotonic() < deadline, proc.stderr.read()
        time.sleep(0.02)
    proc.send_signal(sig)
    assert proc.wait(60) == code
    assert sorted(os.listdir(tmp_path)) == ["long.ngc"]


def _runs_program(folder: Path) -> Path:
    prog = folder / "changes.ngc"
    part = (REPO / "samples" / "tut.ngc").read_text().splitlines()
    body = [line for line in part if line.strip() and not line.strip().upper().startswith(("M2", "M30", "%"))]
    prog.write_text("\n".join(body + ["T1 M6"] + body + ["G4 P0.2"] + body + ["M2"]) + "\n")
    return prog


def test_one_program_on_two_workers_is_byte_identical(tmp_path):
    prog = _runs_program(tmp_path)
    config = load_machine(None)
    serial, pool = tmp_path / "serial.csv", tmp_path / "pool.csv"
    one = compile_to(str(prog), config, str(serial))
    two = compile_to(str(prog), config, str(pool), workers=2)
    assert one.report["solver"]["runs"] == two.report["solver"]["runs"] >= 3  # split at M6, G4, M2
    assert serial.read_bytes() == pool.read_bytes()
    try:
        from dask.distributed import LocalCluster
    except ImportError:
        pytest.skip("dask.distributed cannot be imported (install gcodetraj[dask])")
    dask = tmp_path / "dask.csv"
    with LocalCluster(n_workers=2, processes=True, threads_per_worker=1, dashboard_address=None) as cluster:
        run = CliRunner().invoke(main, ["compile", str(prog), "-o", str(dask), "-q", "--scheduler",
                                        cluster.scheduler_address])
    assert run.exit_code == 0, run.output
    assert dask.read_bytes() == serial.read_bytes()


def test_a_program_without_stops_says_so(tmp_path):
    prog = tmp_path / "one.ngc"
    prog.write_text("G21 G90\nG1 X10 F3000\nG1 Y5\nM2\n")
    run = CliRunner().invoke(main, ["compile", str(prog), "-o", str(tmp_path / "one.csv"), "--jobs", "2"])
    assert run.exit_code == 0, run.output
    assert "no programmed stops" in run.output and "planned in one run" in run.output


def test_a_tool_change_stops_the_machine(tmp_path):
    for text, runs in (("T2 M6\n", 2), ("", 1)):
        prog = tmp_path / "m6.ngc"
        prog.write_text(f"G21 G90\nG1 X10 F3000\n{text}G1 X20\nM2\n")
        result = compile_program(str(prog), load_machine(None))
        near = np.abs(result.table.p[:, 0] - 10) < 0.06  # a row step at 50 mm/s is 0.05 mm
        slowest = np.linalg.norm(result.table.v[near], axis=1).min()
        assert result.report["solver"]["runs"] == runs and (slowest < 0.1) == (runs == 2)


def test_a_failed_check_leaves_no_table(planned, tmp_path, monkeypatch):
    path, config, _ = planned
    from gcodetraj import verify
    from gcodetraj.errors import GcodetrajWarning, VerificationError

    def failing(self):
        return verify.VerifyResult([verify.Check("contour", False, 2.0, "row 7")])

    monkeypatch.setattr(verify.DenseCheck, "result", failing)
    for fmt, name in (("csv", "t.csv"), ("npz", "t.npz"), ("halstreamer", "t.txt")):
        with pytest.raises(VerificationError, match="nothing was written"), \
                pytest.warns(GcodetrajWarning, match="planned in exact mode instead"):  # which fails too
            compile_to(str(path), config, str(tmp_path / name), fmt, report_path=str(tmp_path / "r.json"))
    assert os.listdir(tmp_path) == []


def test_verify_reads_the_program_as_the_header_records(tmp_path):
    """contour.ngc takes its cutter radius from the tool table: verify without --tool-table
    uses the table's record, and fails once that record is gone (the radius is then zero)."""
    samples = Path(__file__).resolve().parents[1] / "samples"
    out = tmp_path / "contour.csv"
    run = CliRunner().invoke(main, ["compile", str(samples / "contour.ngc"), "--tool-table",
                                    str(samples / "tools.tbl"), "-o", str(out), "-q"])
    assert run.exit_code == 0, run.output
    assert CliRunner().invoke(main, ["verify", str(samples / "contour.ngc"), str(out)]).exit_code == 0
    text = out.read_text()
    assert f"# tool_table: {samples / 'tools.tbl'}\n" in text
    unrecorded = tmp_path / "unrecorded.csv"
    unrecorded.write_text("".join(line for line in text.splitlines(True) if not line.startswith("# tool_table")))
    failed = CliRunner().invoke(main, ["verify", str(samples / "contour.ngc"), str(unrecorded)])
    assert failed.exit_code == 1 and "FAILED" in failed.output


@pytest.mark.parametrize("name", ["oloop.ngc", "drill.ngc"])
def test_loops_and_pecks_checked_in_chunks(name):
    """Loops run lines again and a peck cycle's line holds many segments: cut anywhere, the
    chunked check gives the whole table's verdict; rows that jump back to an earlier pass of
    the loop (a table played out of order) fail the order check."""
    config = load_machine(None)
    result = compile_program(str(REPO / "samples" / name), config)
    whole = _feed(result, config, [])
    assert whole.ok, whole.summary()
    n = len(result.table)
    assert _feed(result, config, list(range(1, n, 997))).checks == whole.checks
    assert _feed(result, config, [n // 3, n // 3 + 1, 2 * n // 3]).checks == whole.checks
    if name == "oloop.ngc":  # the second half played again after the whole: back to a passed block
        t = result.table
        back = np.r_[np.arange(n), np.arange(n // 2, n)]
        step = t.t[1] - t.t[0]
        replay = type(t)(np.arange(len(back)) * step, t.p[back], t.v[back], t.a[back], t.j[back], t.line[back], t.meta)
        bad = _feed(type(result)(result.program, None, replay, None, {}), config, [n])
        assert not bad.ok and "order" in [c.name for c in bad.checks if not c.ok]


@pytest.mark.parametrize("suffix", [".csv", ".npz"])
def test_verify_reads_a_table_in_chunks(planned, tmp_path, suffix):
    """verify reads the file chunk by chunk: the verdict equals the whole table's, whatever the
    chunk size; the chunks join to the table read whole."""
    from gcodetraj.emit.read import read_table, table_chunks
    from gcodetraj.verify import verify_chunks

    path, config, result = planned
    out = tmp_path / f"part{suffix}"
    write_outputs(result, str(out), suffix[1:], None)
    whole = read_table(str(out))
    limits, tol = config.limits.to_limits(), config.planner.tolerance_for
    expected = verify_table(whole, result.program, limits, tol)
    for rows in (1, 7, 1000, 10**6):
        meta, chunks = table_chunks(str(out), str(path), rows)
        assert meta == whole.meta
        assert verify_chunks(meta, chunks, result.program, limits, tol).checks == expected.checks
    meta, chunks = table_chunks(str(out), str(path), 999)
    parts = list(chunks)
    assert all(len(c[0]) == 999 for c in parts[:-1])
    for k, col in enumerate((whole.t, whole.p, whole.v, whole.a, whole.j, whole.line)):
        assert np.array_equal(np.concatenate([c[k] for c in parts]), col)


def test_a_bad_row_in_a_later_chunk_names_its_line(planned, tmp_path):
    from gcodetraj.emit.read import table_chunks
    from gcodetraj.emit.sample import TableFormatError

    path, config, result = planned
    out = tmp_path / "part.csv"
    write_outputs(result, str(out), "csv", None)
    lines = out.read_text().splitlines(True)
    bad = len(lines) - 5
    lines[bad] = lines[bad].replace(",", ",x", 1)
    out.write_text("".join(lines))
    _, chunks = table_chunks(str(out), str(path), 100)
    with pytest.raises(TableFormatError, match="not a number") as err:
        list(chunks)
    assert f":{bad + 1}:" in str(err.value)


def test_a_truncated_npz_is_a_clean_error(planned, tmp_path):
    path, config, result = planned
    out = tmp_path / "part.npz"
    write_outputs(result, str(out), "npz", None)
    data = out.read_bytes()
    out.write_bytes(data[: len(data) // 2])
    run = CliRunner().invoke(main, ["verify", str(path), str(out)])
    assert run.exit_code != 0 and "error" in run.output and "Traceback" not in run.output
