"""SIGINT and SIGTERM stop every long command within a second or so, leave no output and no
temporary file, and exit 130 / 143 (CasADi's solvers swallow a KeyboardInterrupt otherwise)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

SAMPLES = Path(__file__).resolve().parents[1] / "samples"
SETTLE_S = 4.0  # let the command get past its imports and into the solver
STOP_WITHIN_S = 5.0  # generous: the machine may be loaded; the mechanism re-raises every 0.1 s


def _long_program(path: Path) -> Path:
    """A zigzag of 4000 arcs of as many radii: minutes of planning in any mode (exact mode plays
    lines in closed form, but solves an NLP per arc shape)."""
    lines = ["G21 G90 G17 G64 P0.001 F3000"] + [f"G{2 + i % 2} X{(i % 2) * 2.0:.1f} Y{i * 0.05:.2f} R{1 + 0.001 * i:.3f}"
                                                for i in range(1, 4001)]
    path.write_text("\n".join(lines + ["M2"]) + "\n")
    return path


def _commands(tmp: Path):
    prog = _long_program(tmp / "long.ngc")
    return {
        "pareto": ["pareto", str(SAMPLES / "sshape.ngc"), "--vmax", "80", "--amax", "500", "--jmax", "20000",
                   "--tmax", "6", "--path", "fit", "-o", str(tmp / "out.csv"), "--front", str(tmp / "front.csv"),
                   "--report", str(tmp / "out.json")],
        "compile": ["compile", str(prog), "-o", str(tmp / "out.csv"), "--report", str(tmp / "out.json")],
        "compile-exact": ["compile", str(prog), "--mode", "exact", "-o", str(tmp / "out.csv")],
    }


@pytest.mark.parametrize("signum, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)], ids=["SIGINT", "SIGTERM"])
@pytest.mark.parametrize("command", ["pareto", "compile", "compile-exact"])
def test_signal_stops_the_command_and_leaves_nothing(tmp_path, command, signum, code):
    args = _commands(tmp_path)[command]
    before = set(os.listdir(tmp_path))
    proc = subprocess.Popen([sys.executable, "-m", "gcodetraj", *args], stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True)
    time.sleep(SETTLE_S)
    assert proc.poll() is None, "the command ended before it could be interrupted"
    sent = time.monotonic()
    proc.send_signal(signum)
    _, err = proc.communicate(timeout=120)
    took = time.monotonic() - sent
    assert proc.returncode == code, err[-1000:]
    assert took < STOP_WITHIN_S, f"stopped {took:.1f} s after the signal"
    assert "interrupted" in err
    assert set(os.listdir(tmp_path)) == before, "output or temporary files were left"
