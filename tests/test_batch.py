"""`gcodetraj compile A B ...`: batch outputs, --jobs, failures, naming rules, Dask."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest
from click.testing import CliRunner

from gcodetraj.cli import main

SAMPLES = Path(__file__).resolve().parents[1] / "samples"
PROGRAMS = sorted(SAMPLES.glob("*.ngc"))
BAD = "G21 G90\nG1 X10 F600\nG1 X Y3\nM2\n"


def run(*args):
    return CliRunner().invoke(main, [str(a) for a in args], catch_exceptions=False)


def outputs(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


def report_without_wall(path: Path) -> dict:
    rep = json.loads(path.read_text())
    assert rep["wall_time_s"] > 0
    del rep["wall_time_s"]
    return rep


@pytest.fixture(scope="module")
def local_runs(tmp_path_factory):
    """The samples compiled with --jobs 1 and --jobs 2 (tables and reports)."""
    tmp = tmp_path_factory.mktemp("batch")
    out = {}
    for jobs in (1, 2):
        res = run("compile", *PROGRAMS, "-o", tmp / f"t{jobs}", "--report", tmp / f"r{jobs}", "--jobs", jobs)
        assert res.exit_code == 0, res.output
        out[jobs] = (tmp / f"t{jobs}", tmp / f"r{jobs}", res.output)
    return out


def test_jobs_1_and_2_give_identical_bytes(local_runs):
    (t1, r1, _), (t2, r2, _) = local_runs[1], local_runs[2]
    assert len(PROGRAMS) >= 2
    assert sorted(outputs(t1)) == sorted(p.stem + ".csv" for p in PROGRAMS)
    assert outputs(t1) == outputs(t2)
    for name in sorted(outputs(r1)):
        assert report_without_wall(r1 / name) == report_without_wall(r2 / name)


def test_summary_table(local_runs):
    text = local_runs[2][2]
    head = next(line for line in text.splitlines() if line.startswith("program"))
    assert head.split() == ["program", "motion", "s", "wall", "s", "verdict"]
    for prog in PROGRAMS:
        row = next(line for line in text.splitlines() if line.startswith(str(prog) + " "))
        motion = json.loads((local_runs[2][1] / (prog.stem + ".json")).read_text())["motion_time_s"]
        assert row.split()[-1] == "ok" and float(row.split()[1]) == pytest.approx(motion, abs=1e-4)
    assert f"{len(PROGRAMS)} programs, {len(PROGRAMS)} ok, 0 failed" in text


@pytest.mark.parametrize("jobs", [1, 2])
def test_broken_program_is_reported_and_others_compile(tmp_path, jobs):
    bad = tmp_path / "bad.ngc"
    bad.write_text(BAD)
    progs = [PROGRAMS[0], bad, PROGRAMS[1]]
    res = run("compile", *progs, "-o", tmp_path / "out", "--jobs", jobs)
    assert res.exit_code == 1
    assert f"{bad}:3:6: error:" in res.output and "Traceback" not in res.output
    assert sorted(outputs(tmp_path / "out")) == sorted([PROGRAMS[0].stem + ".csv", PROGRAMS[1].stem + ".csv"])
    row = next(line for line in res.output.splitlines() if line.startswith(str(bad) + " "))
    assert row.split()[1] == "-" and row.split()[-1] == "FAILED"
    assert "3 programs, 2 ok, 1 failed" in res.output


def test_tables_beside_programs_without_o(tmp_path):
    for prog in PROGRAMS:
        shutil.copy(prog, tmp_path / prog.name)
    res = run("compile", *(tmp_path / p.name for p in PROGRAMS), "--jobs", 2, "--format", "npz")
    assert res.exit_code == 0, res.output
    for prog in PROGRAMS:
        assert (tmp_path / (prog.stem + ".npz")).stat().st_size > 1000


def test_single_program_into_existing_directory(tmp_path):
    res = run("compile", PROGRAMS[0], "-o", tmp_path, "--report", tmp_path)
    assert res.exit_code == 0, res.output
    assert sorted(outputs(tmp_path)) == [PROGRAMS[0].stem + ".csv", PROGRAMS[0].stem + ".json"]


@pytest.mark.parametrize("args,message", [
    (["-o", "-"], "takes one program"),
    (["--jobs", "0"], "--jobs"),
])
def test_usage_errors(tmp_path, args, message):
    res = run("compile", *PROGRAMS, *args)
    assert res.exit_code == 2 and message in res.output
    assert list(tmp_path.iterdir()) == []


def test_two_programs_writing_one_file_is_a_usage_error(tmp_path):
    res = run("compile", PROGRAMS[0], PROGRAMS[0], "-o", tmp_path / "out")
    assert res.exit_code == 2 and "would both write" in res.output
    assert not (tmp_path / "out").exists()


def test_several_programs_need_a_directory(tmp_path):
    file = tmp_path / "x.csv"
    file.write_text("keep")
    res = run("compile", *PROGRAMS, "-o", file)
    assert res.exit_code == 2 and "must be a directory" in res.output
    assert file.read_text() == "keep"


def test_unreachable_scheduler_is_a_clean_error(tmp_path):
    dask = pytest.importorskip("dask", reason="dask[distributed] is not installed")
    pytest.importorskip("dask.distributed", reason="dask[distributed] is not installed")
    with dask.config.set({"distributed.comm.timeouts.connect": "1s"}):
        res = run("compile", *PROGRAMS, "-o", tmp_path / "out", "--scheduler", "tcp://127.0.0.1:1")
    assert res.exit_code == 1 and "cannot reach the Dask scheduler" in res.output
    assert "Traceback" not in res.output


def test_dask_cluster_matches_local_run(local_runs, tmp_path):
    try:
        from dask.distributed import LocalCluster
    except ImportError:
        pytest.skip("dask.distributed cannot be imported (install gcodetraj[dask])")
    with LocalCluster(n_workers=2, processes=True, threads_per_worker=1, dashboard_address=None) as cluster:
        res = run("compile", *PROGRAMS, "-o", tmp_path / "t", "--report", tmp_path / "r",
                  "--scheduler", cluster.scheduler_address)
    assert res.exit_code == 0, res.output
    t1, r1, _ = local_runs[1]
    assert outputs(tmp_path / "t") == outputs(t1)
    for name in sorted(outputs(r1)):
        assert report_without_wall(tmp_path / "r" / name) == report_without_wall(r1 / name)


def test_equal_names_in_different_folders_keep_their_folders(tmp_path):
    """A library with subfolders: a/part.ngc and b/part.ngc go to OUT/a/part.csv and OUT/b/part.csv."""
    text = Path(PROGRAMS[0]).read_text()
    for sub in ("a", "b"):
        (tmp_path / "lib" / sub).mkdir(parents=True)
        (tmp_path / "lib" / sub / "part.ngc").write_text(text)
    res = run("compile", tmp_path / "lib" / "a" / "part.ngc", tmp_path / "lib" / "b" / "part.ngc",
              "-o", tmp_path / "out", "--report", tmp_path / "rep", "-q")
    assert res.exit_code == 0, res.output
    for sub in ("a", "b"):
        assert (tmp_path / "out" / sub / "part.csv").is_file()
        assert (tmp_path / "rep" / sub / "part.json").is_file()
    assert (tmp_path / "out" / "a" / "part.csv").read_bytes() == (tmp_path / "out" / "b" / "part.csv").read_bytes()
