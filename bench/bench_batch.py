"""Benchmark of batch compiles: programs per minute with --jobs 1 and --jobs 2, and their ratio.

    python bench/bench_batch.py              # the samples, each copied 4 times (8 programs)
    python bench/bench_batch.py --repeat 1   # the samples once

Runs `gcodetraj compile PROGRAMS -o DIR -q --jobs N` as a fresh process (so the figure
includes start-up and, for N > 1, the worker pool), best of --rounds, and checks that both
runs wrote byte-identical tables. The copies have distinct names, so every program is really
compiled. The load average printed beside each figure shows how busy the machine was: other load
distorts the ratio (on 2 CPUs, 2 workers can at best double the rate).
"""

from __future__ import annotations

import argparse
import filecmp
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def batch(programs: list[Path], out: Path, jobs: int) -> float:
    cmd = [sys.executable, "-m", "gcodetraj", "compile", *map(str, programs), "-o", str(out), "-q", "--jobs", str(jobs)]
    t0 = time.perf_counter()
    res = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT)
    wall = time.perf_counter() - t0
    if res.returncode != 0:
        sys.exit(f"batch failed:\n{res.stdout}\n{res.stderr}")
    return wall


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=4, help="copies of each sample")
    ap.add_argument("--rounds", type=int, default=2, help="runs per setting; the best counts")
    args = ap.parse_args()
    samples = sorted((ROOT / "samples").glob("*.ngc"))
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        programs = []
        for k in range(args.repeat):
            for s in samples:
                programs.append(tmp / f"{s.stem}-{k}.ngc")
                shutil.copy(s, programs[-1])
        rate = {}
        for jobs in (1, 2):
            load = os.getloadavg()[0]
            wall = min(batch(programs, tmp / f"out{jobs}", jobs) for _ in range(args.rounds))
            rate[jobs] = 60.0 * len(programs) / wall
            print(f"--jobs {jobs}: {len(programs)} programs in {wall:6.2f} s = {rate[jobs]:6.1f} programs/min "
                  f"({os.cpu_count()} CPUs, load average {load:.2f} before)")
            print(f"    $ gcodetraj compile {' '.join(p.name for p in programs[:2])} ... -o out -q --jobs {jobs}")
        same = all(filecmp.cmp(tmp / "out1" / (p.stem + ".csv"), tmp / "out2" / (p.stem + ".csv"), shallow=False)
                   for p in programs)
        print(f"ratio jobs2/jobs1: {rate[2] / rate[1]:.2f}  (tables byte-identical: {same})")


if __name__ == "__main__":
    main()
