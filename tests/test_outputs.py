"""Where -o points: a symlink's target is replaced, devices and FIFOs are written through, a
full disk is a clean error, and a missing folder is refused before any planning."""

from __future__ import annotations

import os
import stat
import subprocess
import sys
import threading
from pathlib import Path

import pytest
from click.testing import CliRunner

from gcodetraj.cli import main
from gcodetraj.emit.atomic import atomic_write
from gcodetraj.errors import GcodetrajError

SAMPLES = Path(__file__).resolve().parents[1] / "samples"
PROGRAM = str(SAMPLES / "pocket.ngc")
HEADER = "t,x,y,z,vx,vy,vz,ax,ay,az,jx,jy,jz,line"


def compile_to(out, *extra):
    return CliRunner().invoke(main, ["compile", PROGRAM, "-o", str(out), "-q", *extra])


def test_a_symlink_keeps_pointing_at_its_target_which_gets_the_table(tmp_path):
    target = tmp_path / "real.csv"
    target.write_text("old\n")
    link = tmp_path / "link.csv"
    link.symlink_to(target)
    res = compile_to(link)
    assert res.exit_code == 0, res.output
    assert link.is_symlink() and os.readlink(link) == str(target)
    assert HEADER in target.read_text()


@pytest.mark.skipif(not os.path.exists("/dev/null"), reason="no /dev/null")
def test_dev_null_is_written_through_not_replaced(tmp_path):
    res = compile_to("/dev/null")
    assert res.exit_code == 0, res.output
    assert stat.S_ISCHR(os.stat("/dev/null").st_mode)


@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="no /dev/full")
def test_a_full_device_is_a_clean_error():
    res = compile_to("/dev/full")
    assert res.exit_code == 1
    assert "/dev/full" in res.output and "No space left on device" in res.output
    assert "Traceback" not in res.output and "internal error" not in res.output
    assert stat.S_ISCHR(os.stat("/dev/full").st_mode)


def test_a_fifo_is_written_through(tmp_path):
    fifo = tmp_path / "table.fifo"
    os.mkfifo(fifo)
    got = []
    reader = threading.Thread(target=lambda: got.append(fifo.read_text()))
    reader.start()
    res = compile_to(fifo)
    reader.join(timeout=60)
    assert res.exit_code == 0, res.output
    assert stat.S_ISFIFO(os.stat(fifo).st_mode)
    assert got and HEADER in got[0]


@pytest.fixture
def no_planning(monkeypatch):
    """Planning fails loudly: a check that passes with this ran before the plan."""
    import gcodetraj.api

    def planner(mode):
        raise AssertionError("planned before the output was checked")

    monkeypatch.setattr(gcodetraj.api, "planner", planner)


def test_a_missing_folder_is_refused_before_planning_and_never_made(tmp_path, no_planning):
    out = tmp_path / "nope" / "dir" / "out.csv"
    res = compile_to(out)
    assert res.exit_code == 1
    assert f"the folder {tmp_path / 'nope' / 'dir'} does not exist; make it first" in res.output
    assert not (tmp_path / "nope").exists()


def test_an_unwritable_folder_is_named_before_planning(no_planning):
    res = compile_to("/proc/nope.csv")
    assert res.exit_code == 1 and "cannot write in the folder /proc" in res.output


def test_a_directory_is_refused_by_the_writer(tmp_path):
    with pytest.raises(GcodetrajError, match="is a directory"):
        with atomic_write(tmp_path) as f:
            f.write("x")


def test_stdout_closed_by_head_ends_quietly():
    cmd = f"{sys.executable} -m gcodetraj compile {PROGRAM} -o - -q | head -1"
    res = subprocess.run(["bash", "-o", "pipefail", "-c", cmd], capture_output=True, text=True, timeout=300)
    assert res.stdout.startswith("#")
    assert "internal error" not in res.stderr and "BrokenPipe" not in res.stderr
    assert res.returncode in (0, 141), res.stderr  # 141: head's SIGPIPE status through pipefail
