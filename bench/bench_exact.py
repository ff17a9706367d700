"""Exact mode on our reconstructions of the thesis's chapter-4 studies: hull-guaranteed (the
product) against the grid method (STOTG, limits only at the grid points).

    python bench/bench_exact.py [star|butterfly ...]

star (ch. 4.5.2): one G5.2 cubic NURBS, v 80, a 500, j 10000, N = 30.
butterfly (ch. 4.5.3): Fay's curve as one G5.2 order-6 B-spline with 101 control points,
v 80, a 1000, j 20000, N = 50 and 150.
Motion and solve times, plan wall and CPU time (solver already built), the dense worst ratios
of the sampled table to the limits and the verify verdict; the thesis's figures beside. The thesis's
geometry is not published: compare trends and ratios (hull vs grid), not absolute times.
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

from gcodetraj.config import load_machine  # noqa: E402
from gcodetraj.emit.sample import sample  # noqa: E402
from gcodetraj.gcode.load import load_program  # noqa: E402
from gcodetraj.plan.exact import plan_exact  # noqa: E402
from gcodetraj.verify import verify_table  # noqa: E402
from star_sample import star_gcode  # noqa: E402

# study: (G-code, limits, [(N, {method: (thesis motion s, thesis compute s)})])
STUDIES = {
    "star": (star_gcode, (80, 500, 10000), [(30, {"hull": (2.21, 0.45), "grid": (2.31, 0.8)})]),
    "butterfly": (butterfly_gcode, (80, 1000, 20000), [(50, {"hull": (6.08, 1.76), "grid": (4.44, 8.82)}),
                                                       (150, {"hull": (5.0, 85.6), "grid": (4.45, 206.85)})]),
}


def run(name: str) -> None:
    gcode, (v, a, j), cases = STUDIES[name]
    config = load_machine(None, {"limits": {"vmax": v, "amax": a, "jmax": j}})
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / f"{name}.ngc"
        path.write_text(gcode())
        program = load_program(str(path))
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
    names = sys.argv[1:] or list(STUDIES)
    for bad in set(names) - set(STUDIES):
        sys.exit(f"unknown study {bad!r}: expected {', '.join(STUDIES)}")
    for name in names:
        run(name)


if __name__ == "__main__":
    main()
