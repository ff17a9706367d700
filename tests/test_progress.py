"""The progress bar: on a terminal only, never with --quiet or when stderr is piped."""

from __future__ import annotations

import os
import pty
import select
import subprocess
import sys
from pathlib import Path

import pytest

from gcodetraj.progress import progress_bar, wanted

SAMPLES = Path(__file__).resolve().parents[1] / "samples"
ROOT = SAMPLES.parent


def compile_on_tty(tmp_path, *extra) -> str:
    """Run `gcodetraj compile` with stderr on a pseudo-terminal; return what it showed."""
    master, slave = pty.openpty()
    env = dict(os.environ, TERM="xterm", COLUMNS="120")
    cmd = [sys.executable, "-m", "gcodetraj", "compile", str(SAMPLES / "tut.ngc"), "-o", str(tmp_path / "t.csv"), *extra]
    proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=slave, cwd=ROOT, env=env)
    os.close(slave)
    chunks = []
    while True:
        ready, _, _ = select.select([master], [], [], 120)
        if not ready:
            proc.kill()
            pytest.fail("compile did not finish")
        try:
            data = os.read(master, 65536)
        except OSError:  # the child closed the terminal
            break
        if not data:
            break
        chunks.append(data)
    os.close(master)
    assert proc.wait(60) == 0
    return b"".join(chunks).decode("utf-8", "replace")


def test_bar_on_a_terminal(tmp_path):
    shown = compile_on_tty(tmp_path)
    assert "pieces" in shown and "pieces/s" in shown and "left" in shown
    assert "tut.ngc: motion" in shown


def test_quiet_hides_the_bar_and_the_summary(tmp_path):
    shown = compile_on_tty(tmp_path, "--quiet")
    assert "pieces/s" not in shown and "tut.ngc: motion" not in shown


def test_no_bar_when_piped(tmp_path):
    cmd = [sys.executable, "-m", "gcodetraj", "compile", str(SAMPLES / "tut.ngc"), "-o", str(tmp_path / "t.csv")]
    res = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert res.returncode == 0
    lines = res.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("tut.ngc: motion") and "\x1b" not in res.stderr
    for key in ("worst limit ratio", "worst contour error", "mm at line", "mm tolerance)", "wall"):
        assert key in lines[0]


def test_disabled_bar_is_none_and_not_a_tty_means_off():
    with progress_bar("x", "pieces", enabled=False) as tick:
        assert tick is None

    class Piped:
        def isatty(self):
            return False

    assert wanted(False, Piped()) is False


def test_planner_reports_every_window():
    from gcodetraj.api import compile_program
    from gcodetraj.config import load_machine

    calls = []
    compile_program(str(SAMPLES / "pocket.ngc"), load_machine(None, {}), progress=lambda d, n: calls.append((d, n)))
    total = calls[-1][1]
    assert calls == [(k, total) for k in range(1, total + 1)] and total >= 27
