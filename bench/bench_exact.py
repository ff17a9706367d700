"""Exact mode against the velocity+acceleration lower bound, and against the grid method.

    python bench/bench_exact.py [bound] [thesis]     (both by default)

bound: v 80, a 500, j 10000 and each program's feed, on our star (F50) and butterfly (F40)
reconstructions and corpus NURBS programs. For each, the time-optimal rest-to-rest traversal
of exact mode's pieces under per-axis v and a and the feed, no jerk (bench/va_bound.py): no
trajectory along the path that keeps the limits is faster. First its grid convergence
(2k, 8k, 32k points per piece), then exact-mode motion time / bound, solve time (IPOPT wall
time, solver built beforehand) and the plan's CPU time (the machine may be shared: CPU time is
the steadier figure). Corpus programs: their G5.2 pieces (their short G0/G1 moves are
jerk-bound, 1.2-1.8x the v+a bound whatever the planner) and the whole program.

thesis: our reconstructions of the thesis's chapter-4 studies, hull-guaranteed (the product)
against the grid method (STOTG, limits only at the grid points): star (ch. 4.5.2) v 80, a 500,
j 10000, N = 30; butterfly (ch. 4.5.3, Fay's curve as one order-6 B-spline of 101 control
points) v 80, a 1000, j 20000, N = 50 and 150. Motion, solve, plan wall and CPU time, the dense
worst ratios of the sampled table to the limits, the verify verdict, the thesis's figures
beside. The thesis's geometry is not published: compare trends and ratios, not absolute times.
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from butterfly_sample import butterfly_gcode  # noqa: E402
from star_sample import star_gcode  # noqa: E402
from va_bound import is_curve, piece_bound, program_bound  # noqa: E402

from gcodetraj.config import load_machine  # noqa: E402
from gcodetraj.emit.sample import sample  # noqa: E402
from gcodetraj.gcode.load import load_program  # noqa: E402
from gcodetraj.plan.exact import plan_exact  # noqa: E402
from gcodetraj.plan.exact_path import smooth_chains  # noqa: E402
from gcodetraj.verify import verify_table  # noqa: E402

CORPUS = Path(__file__).resolve().parents[2] / "shared" / "corpus" / "linuxcnc" / "nc_files" / "nurbs" / "G5"
LIMITS = (80, 500, 10000)
# name: (G-code text or corpus file, [N, ...]; None = the default spans)
BOUND_CASES = {
    "star F50": (lambda: star_gcode(feed_mm_min=3000), [None]),
    "butterfly F40": (lambda: butterfly_gcode(feed_mm_min=2400), [None, 150]),
    "trident-xy-yz-zx (F5)": ("trident-xy-yz-zx.ngc", [None]),
    "nurbs-xy (F1.67)": ("nurbs-xy.ngc", [None]),
    "leto-xy (F1.67)": ("leto-xy.ngc", [None]),
}
GRIDS = (2000, 8000, 32000)
# study: (G-code, limits, [(N, {method: (thesis motion s, thesis compute s)})])
STUDIES = {
    "star": (star_gcode, (80, 500, 10000), [(30, {"hull": (2.21, 0.45), "grid": (2.31, 0.8)})]),
    "butterfly": (butterfly_gcode, (80, 1000, 20000), [(50, {"hull": (6.08, 1.76), "grid": (4.44, 8.82)}),
                                                       (150, {"hull": (5.0, 85.6), "grid": (4.45, 206.85)})]),
}


def _load(source) -> object:
    if isinstance(source, str):
        return load_program(str(CORPUS / source))
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "bench.ngc"
        path.write_text(source())
        return load_program(str(path))


def _config(v, a, j):
    return load_machine(None, {"limits": {"vmax": v, "amax": a, "jmax": j}})


def run_bound() -> None:
    config = _config(*LIMITS)
    limits = config.limits.to_limits()
    print(f"exact mode against the v+a bound (v {LIMITS[0]}, a {LIMITS[1]}, j {LIMITS[2]}, programmed F)")
    print(f"{'program':<24} {'N':>5} {'curves s':>9} {'bound s':>9} {'ratio':>6} {'program s':>9} {'bound s':>9} "
          f"{'ratio':>6} {'solve s':>8} {'cpu s':>6}  bound at " + ", ".join(f"{g // 1000}k" for g in GRIDS))
    for name, (source, spans) in BOUND_CASES.items():
        if isinstance(source, str) and not (CORPUS / source).exists():
            print(f"{name:<24} (corpus not present)")
            continue
        program = _load(source)
        curves = [c for c in smooth_chains(program) if is_curve(c)]
        conv = [sum(piece_bound(c, limits, g) for c in curves) for g in GRIDS]
        bound_curves, bound_all = conv[-1], program_bound(program, limits, GRIDS[-1])
        for n in spans:
            plan_exact(program, config, n_spans=n)  # build the solvers once
            cpu = time.process_time()
            plan = plan_exact(program, config, n_spans=n)
            cpu = time.process_time() - cpu
            moving = [p for p in plan.trajectory.pieces if hasattr(p, "path")]
            t_curves = sum(p.duration for p in moving if is_curve(p.path.chain))
            t_all = plan.trajectory.duration
            label = "auto" if n is None else str(n)
            print(f"{name:<24} {label:>5} {t_curves:9.3f} {bound_curves:9.4f} {t_curves / bound_curves:6.3f} "
                  f"{t_all:9.3f} {bound_all:9.4f} {t_all / bound_all:6.3f} {plan.stats.solve_s:8.3f} {cpu:6.3f}  "
                  + ", ".join(f"{b:.5f}" for b in conv))


def run_thesis(name: str) -> None:
    gcode, (v, a, j), cases = STUDIES[name]
    config = _config(v, a, j)
    program = _load(gcode)
    seg = program.segments[0]
    print(f"{name}: one G5.2 block, order {seg.degree + 1}, {len(seg.control_points)} control points, "
          f"{seg.length:.1f} mm; v {v}, a {a}, j {j}")
    print(f"{'N':>4} {'method':<6} {'motion s':>9} {'solve s':>8} {'plan s':>7} {'cpu s':>6} {'iter':>5} {'v':>6} {'a':>6} "
          f"{'j':>6}  verify   thesis (motion / compute)")
    for n, thesis in cases:
        for method in ("hull", "grid"):
            plan_exact(program, config, method=method, n_spans=n)  # build the solver once
            cpu = time.process_time()
            plan = plan_exact(program, config, method=method, n_spans=n)
            cpu = time.process_time() - cpu
            table = sample(plan.trajectory, config.planner.period)
            check = verify_table(table, program, config.limits.to_limits(), lambda s: 1e-6)
            lv, la, lj = config.limits.to_limits()
            ratios = [np.abs(table.v).max(axis=0).max() / lv.min(), np.abs(table.a).max(axis=0).max() / la.min(),
                      np.abs(table.j).max(axis=0).max() / lj.min()]
            tm, tc = thesis[method]
            print(f"{n:4d} {method:<6} {plan.trajectory.duration:9.3f} {plan.stats.solve_s:8.3f} "
                  f"{plan.stats.wall_s:7.3f} {cpu:6.3f} {plan.stats.iterations:5d} {ratios[0]:6.3f} {ratios[1]:6.3f} "
                  f"{ratios[2]:6.3f}  {'OK  ' if check.ok else 'FAIL'}   {tm:.2f} s / {tc:.2f} s")


def main() -> None:
    parts = sys.argv[1:] or ["bound", "thesis"]
    for bad in set(parts) - {"bound", "thesis"}:
        sys.exit(f"unknown part {bad!r}: expected bound, thesis")
    if "bound" in parts:
        run_bound()
    if "thesis" in parts:
        for name in STUDIES:
            run_thesis(name)


if __name__ == "__main__":
    main()
