"""Benchmark of `gcodetraj compile`: motion time, wall time, contour error, throughput.

    python -m bench.bench_compile            # all studies (from the repository root)
    python -m bench.bench_compile --quick    # samples at 0.2 mm only

Prints, for each sample and tolerance, the motion time, the compile wall and CPU time (CPU
time is the steadier figure on a shared machine), the worst limit ratio and the max contour
error over the tolerance (must be <= 1), with the command line that reproduces it. Baselines measured in the same run: exact stop at every block (the motion
time a naive planner gets) and, for wall time, the front end alone on the same program.
Throughput is measured on a 5000-move CAM-style program of tiny G1 moves (written here,
deterministic) at 0.01 mm.
"""

from __future__ import annotations

import argparse
import math
import tempfile
import time
from pathlib import Path

import numpy as np

from gcodetraj.api import compile_program
from gcodetraj.config import load_machine
from gcodetraj.gcode.load import load_program
from gcodetraj.plan.coupled import rest_to_rest
from gcodetraj.plan.pieces import build_pieces

ROOT = Path(__file__).resolve().parents[1]
LIMITS = {"vmax": [80.0] * 3, "amax": [500.0] * 3, "jmax": [10000.0] * 3}


def cam_program(n_moves: int = 5000, seed: int = 7) -> str:
    """Tiny G1 moves (0.05-0.3 mm, 3 decimals) along a wavy contour with a few sharp turns."""
    rng = np.random.default_rng(seed)
    steps = rng.uniform(0.05, 0.3, n_moves)
    heading = 0.0
    pos = np.zeros(2)
    lines = ["G21 G90 G17 G94", "G0 X0 Y0 Z0", "F3000"]
    for i, step in enumerate(steps):
        heading += 0.04 * math.sin(i / 40.0) + (math.pi / 2 if i % 700 == 699 else 0.0)
        pos = pos + step * np.array([math.cos(heading), math.sin(heading)])
        lines.append(f"G1 X{pos[0]:.3f} Y{pos[1]:.3f}")
    lines.append("M2")
    return "\n".join(lines) + "\n"


def exact_stop_time(program, config) -> float:
    lim = config.limits.to_limits()
    pieces = build_pieces(program, config.planner)
    return sum(rest_to_rest(p, config.planner.control_points, lim).duration for p in pieces)


def study(path: Path, tol: float) -> dict:
    config = load_machine(None, {"limits": LIMITS, "planner": {"tolerance": tol}})
    t0 = time.perf_counter()
    program = load_program(str(path))
    front = time.perf_counter() - t0
    t0, c0 = time.perf_counter(), time.process_time()
    result = compile_program(str(path), config)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    r = result.report
    worst = max(max(r["max_ratio"][q]) for q in ("v", "a", "j"))
    return {
        "program": path.name, "tol": tol, "blocks": len(program.segments),
        "motion_s": r["motion_time_s"], "exact_stop_s": exact_stop_time(program, config),
        "wall_s": wall, "cpu_s": cpu, "front_s": front, "worst_ratio": worst,
        "dev_over_tol": r["max_contour_error_ratio"],
        "fallbacks": len(r["solver"]["fallbacks"]), "windows": r["solver"]["windows"],
    }


def show(row: dict, cmd: str) -> None:
    print(f"{row['program']:<14} tol {row['tol']:<6g} blocks {row['blocks']:>5}  motion {row['motion_s']:7.3f} s "
          f"(exact-stop {row['exact_stop_s']:7.3f} s, ratio {row['motion_s'] / row['exact_stop_s']:.3f})  "
          f"wall {row['wall_s']:7.2f} s ({row['blocks'] / row['wall_s']:7.1f} blocks/s, "
          f"front end {row['front_s'] / row['wall_s']:.3f} of it; cpu {row['cpu_s']:.2f} s, "
          f"{row['blocks'] / row['cpu_s']:.1f} blocks/cpu-s)  worst limit {row['worst_ratio']:.4f}  "
          f"dev/tol {row['dev_over_tol']:.3f}  windows {row['windows']} fallbacks {row['fallbacks']}")
    print(f"    $ {cmd}")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args()
    tols = (0.2,) if args.quick else (0.2, 0.01, 0.001)
    lim = "--vmax 80 --amax 500 --jmax 10000"
    for name in ("tut.ngc", "pocket.ngc"):
        for tol in tols:
            path = ROOT / "samples" / name
            show(study(path, tol), f"gcodetraj compile samples/{name} {lim} --tol {tol} --report r.json")
    if not args.quick:
        with tempfile.TemporaryDirectory() as tmp:
            cam = Path(tmp) / "cam5000.ngc"
            cam.write_text(cam_program())
            show(study(cam, 0.01), f"python -c 'from bench.bench_compile import cam_program; "
                                   f"print(cam_program(), end=\"\")' > cam5000.ngc && "
                                   f"gcodetraj compile cam5000.ngc {lim} --tol 0.01")


if __name__ == "__main__":
    main()
