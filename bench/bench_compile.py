"""Benchmark of `gcodetraj compile` (coupled mode): the table of issue 16.

    python -m bench.bench_compile                  # peers, samples, CAM throughput
    python -m bench.bench_compile --quick          # peers and samples at 0.2 mm only
    python -m bench.bench_compile --scaling        # also CAM planning time at 1000/5000/20000 moves

All with v 80, a 500, j 10000 per axis (mm/s, mm/s^2, mm/s^3). Printed:
- peers: OMG-tools' pocket (samples/pocket.ngc from X3 Y0), the 40 x 30 mm square and the
  line-arc-line at 0.2 and 0.01 mm, motion time against OMG-tools' published figures;
- samples: every program in samples/ at 0.2 / 0.01 / 0.001 mm, coupled motion against exact
  mode's (`--mode exact`) in the same run, compile wall time against the motion it plans, and
  tut's 0.001 / 0.2 mm motion ratio;
- cam: a 5000-move CAM-style program of tiny G1 moves (written here, deterministic) at 0.01 mm,
  blocks per second of compile wall time (plan + sample + dense check) and of CPU time, and with
  --scaling the planning time alone at 1000 / 5000 / 20000 moves (it should grow linearly), wall
  and CPU (on a shared machine the CPU time is the steadier figure), and the runs of tiny moves
  planned along a fitted curve (plan/compress.py).
Every compile passes the dense check (compile_program raises otherwise). Each table also gives
the LP solves and the NLP solves (the polish's, one per polished run, and exact mode's where it
was solved to be compared; both deterministic, the planning cost independent of the load) and
per tolerance the sums of motion, LPs and compile wall and CPU time. Wall times depend on the machine's load;
compare runs made back to back.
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
from gcodetraj.plan.coupled import plan_coupled
from gcodetraj.plan.exact import plan_exact

ROOT = Path(__file__).resolve().parents[1]
LIMITS = {"vmax": [80.0] * 3, "amax": [500.0] * 3, "jmax": [10000.0] * 3}
LIM_FLAGS = "--vmax 80 --amax 500 --jmax 10000"
SQUARE = "G21 G90 G17\nG1 X40 Y0 F99999\nG1 X40 Y30\nG1 X0 Y30\nG1 X0 Y0\nM2\n"
LINE_ARC_LINE = "G21 G90 G17\nG1 X50 Y0 F99999\nG3 X60 Y10 I0 J10\nG1 X60 Y50\nM2\n"
# OMG-tools' motion times (s) at 0.2 and 0.01 mm, from issue 16.
PEERS = (("pocket", None, (3.0, 0.0, 0.0), (5.977, 7.048)),
         ("square", SQUARE, (0.0, 0.0, 0.0), (2.310, 2.640)),
         ("line-arc-line", LINE_ARC_LINE, (0.0, 0.0, 0.0), (1.546, 1.636)))
SAMPLES = ("tut.ngc", "pocket.ngc", "star.ngc", "sshape.ngc", "gemini.ngc")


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


def config_for(tol: float):
    return load_machine(None, {"limits": LIMITS, "planner": {"tolerance": tol}})


def compiled(path: Path, tol: float, start=(0.0, 0.0, 0.0)) -> dict:
    """Compile (plan, sample, dense check) and time it."""
    t0, c0 = time.perf_counter(), time.process_time()
    r = compile_program(str(path), config_for(tol), start=start).report
    return {"motion": r["motion_time_s"], "wall": time.perf_counter() - t0, "cpu": time.process_time() - c0,
            "dev": r["max_contour_error_ratio"], "fallbacks": len(r["solver"]["fallbacks"]),
            "lps": r["solver"].get("lp_solves", 0), "nlps": r["solver"].get("nlp_solves", 0),
            "worst": max(max(r["max_ratio"][q]) for q in ("v", "a", "j"))}


class Totals:
    """Motion, LP solves and compile wall and CPU time summed per tolerance."""

    def __init__(self):
        self.by_tol: dict[float, list[float]] = {}

    def add(self, tol: float, row: dict) -> None:
        t = self.by_tol.setdefault(tol, [0.0, 0, 0.0, 0.0])
        for i, key in enumerate(("motion", "lps", "wall", "cpu")):
            t[i] += row[key]

    def show(self) -> None:
        for tol, (motion, lps, wall, cpu) in self.by_tol.items():
            print(f"  total at {tol:g}: motion {motion:.3f} s, {lps} LPs, compile wall {wall:.2f} s, cpu {cpu:.2f} s")


def peers(tmp: Path) -> None:
    print("peers: coupled motion vs OMG-tools (s)")
    print(f"  {'program':<14} {'tol':>5} {'coupled':>8} {'OMG':>6} {'ratio':>7} {'wall':>6} {'LPs':>6} {'NLPs':>5} "
          f"{'dev/tol':>7}")
    total = Totals()
    for name, text, start, omg in PEERS:
        path = ROOT / "samples" / "pocket.ngc" if text is None else tmp / f"{name}.ngc"
        if text is not None:
            path.write_text(text)
        for tol, ref in zip((0.2, 0.01), omg):
            row = compiled(path, tol, start)
            total.add(tol, row)
            print(f"  {name:<14} {tol:>5g} {row['motion']:8.3f} {ref:6.3f} {row['motion'] / ref:7.4f} "
                  f"{row['wall']:6.2f} {row['lps']:>6} {row['nlps']:>5} {row['dev']:7.3f}")
    total.show()
    print(f"    $ gcodetraj compile samples/pocket.ngc --start 3,0,0 {LIM_FLAGS} --tol 0.2 (square and "
          "line-arc-line: SQUARE, LINE_ARC_LINE in bench/bench_compile.py)")


def samples(tols) -> None:
    print("samples: coupled vs exact mode motion (s), compile wall (s)")
    print(f"  {'program':<12} {'tol':>6} {'coupled':>8} {'exact':>8} {'c/e':>6} {'wall':>7} {'wall/motion':>11} "
          f"{'LPs':>6} {'NLPs':>5} {'dev/tol':>7} {'fallbacks':>9}")
    tut = {}
    total = Totals()
    for name in SAMPLES:
        path = ROOT / "samples" / name
        for tol in tols:
            row = compiled(path, tol)
            total.add(tol, row)
            exact = plan_exact(load_program(str(path)), config_for(tol)).trajectory.duration
            flag = "" if row["motion"] <= exact * (1 + 1e-9) else "  SLOWER THAN EXACT"
            print(f"  {name:<12} {tol:>6g} {row['motion']:8.3f} {exact:8.3f} {row['motion'] / exact:6.3f} "
                  f"{row['wall']:7.2f} {row['wall'] / row['motion']:11.3f} {row['lps']:>6} {row['nlps']:>5} "
                  f"{row['dev']:7.3f} {row['fallbacks']:>9}{flag}")
            if name == "tut.ngc":
                tut[tol] = row["motion"]
    total.show()
    if 0.001 in tut and 0.2 in tut:
        print(f"  tut 0.001 / 0.2 mm motion: {tut[0.001] / tut[0.2]:.3f} (aim <= 1.25)")
    print(f"    $ gcodetraj compile samples/NAME {LIM_FLAGS} --tol TOL [--mode exact] --report r.json")


def cam(tmp: Path, scaling: bool) -> None:
    path = tmp / "cam5000.ngc"
    path.write_text(cam_program())
    row = compiled(path, 0.01)
    print(f"cam5000 at 0.01 mm: motion {row['motion']:.3f} s, wall {row['wall']:.2f} s "
          f"({5000 / row['wall']:.1f} blocks/s), cpu {row['cpu']:.2f} s ({5000 / row['cpu']:.1f} blocks/cpu-s), "
          f"{row['lps']} LPs, dev/tol {row['dev']:.3f}, worst limit {row['worst']:.4f}, fallbacks {row['fallbacks']}")
    print("    $ python -c 'from bench.bench_compile import cam_program; print(cam_program(), end=\"\")' "
          f"> cam5000.ngc && gcodetraj compile cam5000.ngc {LIM_FLAGS} --tol 0.01")
    if not scaling:
        return
    print("cam planning time (plan only) vs moves:")
    for n in (1000, 5000, 20000):
        p = tmp / f"cam{n}.ngc"
        p.write_text(cam_program(n))
        program = load_program(str(p))
        t0, c0 = time.perf_counter(), time.process_time()
        res = plan_coupled(program, config_for(0.01))
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        print(f"  {n:>6} moves: plan {wall:7.2f} s, {n / wall:7.1f} blocks/s, {wall / n * 1e3:.3f} ms/block, "
              f"cpu {cpu:7.2f} s, {cpu / n * 1e3:.3f} ms/block, motion {res.trajectory.duration:.3f} s, "
              f"runs fitted {getattr(res.stats, 'compressed_runs', 0)}")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="peers and samples at 0.2 mm only")
    ap.add_argument("--scaling", action="store_true", help="CAM planning time at 1000/5000/20000 moves")
    ap.add_argument("--only", choices=("peers", "samples", "cam"), help="one part of the table")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        if args.only in (None, "peers"):
            peers(Path(tmp))
        if args.only in (None, "samples"):
            samples((0.2,) if args.quick else (0.2, 0.01, 0.001))
        if args.only in (None, "cam") and not args.quick:
            cam(Path(tmp), args.scaling)


if __name__ == "__main__":
    main()
