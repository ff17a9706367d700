"""Front-end throughput: parse + interpret, in blocks per second, on the largest CAM program.

    python bench/bench_frontend.py             # tiger.nc (67k lines), best of 5
    python bench/bench_frontend.py FILE --repeat 3

The corpus is shared/corpus beside the repository, or $GCODETRAJ_CORPUS. Reading and
decoding the file is timed apart; the figure that counts is parse + interpret ("both", wall
clock; its CPU time is shown too, steadier on a busy machine). Aim: at least 50,000 blocks/s.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from gcodetraj.gcode.interpret import interpret  # noqa: E402
from gcodetraj.gcode.load import read_text  # noqa: E402
from gcodetraj.gcode.parse import parse_program  # noqa: E402

TIGER = "cam/CauldronDevelopmentLLC__CAMotics/examples/tiger/tiger.nc"


def main(argv: list[str]) -> int:
    corpus = Path(os.environ.get("GCODETRAJ_CORPUS", REPO.parent / "shared" / "corpus"))
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("program", nargs="?", default=str(corpus / TIGER))
    ap.add_argument("--repeat", type=int, default=5, help="runs; the best is reported")
    args = ap.parse_args(argv)
    path = Path(args.program)
    if not path.is_file():
        print(f"no program at {path} (set GCODETRAJ_CORPUS)", file=sys.stderr)
        return 2
    t = time.perf_counter()
    text = read_text(path)
    t_read = time.perf_counter() - t
    best = {"parse": math.inf, "interpret": math.inf, "both": math.inf, "both, CPU": math.inf}
    for _ in range(args.repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        parsed = parse_program(text, str(path))
        t1 = time.perf_counter()
        program = interpret(parsed, str(path))
        t2, c2 = time.perf_counter(), time.process_time()
        for key, seconds in (("parse", t1 - t0), ("interpret", t2 - t1), ("both", t2 - t0),
                             ("both, CPU", c2 - c0)):
            best[key] = min(best[key], seconds)
    n = len(parsed.blocks)
    print(f"{path.name}: {n} blocks, {len(program.items)} items; read {t_read * 1e3:.0f} ms; "
          f"best of {args.repeat}")
    for key, seconds in best.items():
        print(f"  {key:10s} {seconds * 1e3:7.0f} ms  {n / seconds:9.0f} blocks/s")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
