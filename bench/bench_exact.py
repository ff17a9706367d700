"""Exact mode on our star reconstruction (thesis ch. 4.5.2): hull-guaranteed vs grid (STOTG).

    python bench/bench_exact.py [N]

v 80, a 500, j 10000, N = 30. The thesis's star geometry is not published: compare trends.
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from gcodetraj.api import verification_limits  # noqa: E402
from gcodetraj.config import load_machine  # noqa: E402
from gcodetraj.emit.sample import sample  # noqa: E402
from gcodetraj.gcode.load import load_program  # noqa: E402
from gcodetraj.plan.exact import plan_exact  # noqa: E402
from gcodetraj.verify import verify_table  # noqa: E402
from star_sample import star_gcode  # noqa: E402

THESIS = {"hull": (2.21, 0.45), "grid": (2.31, 0.8)}


def main() -> None:
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 30
    config = load_machine(None, {"limits": {"vmax": 80, "amax": 500, "jmax": 10000}})
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "star.ngc"
        path.write_text(star_gcode())
        program = load_program(str(path))
    print(f"star reconstruction: one G5.2 cubic NURBS, {program.segments[0].length:.1f} mm; N = {n}")
    print(f"{'method':<6} {'motion s':>9} {'solve s':>8} {'plan s':>7} {'v':>6} {'a':>6} {'j':>6}  verify"
          f"   thesis (motion / compute)")
    for method in ("hull", "grid"):
        plan_exact(program, config, method=method, n_spans=n)  # build the solver once
        plan = plan_exact(program, config, method=method, n_spans=n)
        table = sample(plan.trajectory, config.planner.period)
        check = verify_table(table, program, verification_limits(config), lambda s: 1e-6)
        v, a, j = config.limits.arrays()
        ratios = [np.abs(table.v).max(axis=0).max() / v.min(), np.abs(table.a).max(axis=0).max() / a.min(),
                  np.abs(table.j).max(axis=0).max() / j.min()]
        tm, tc = THESIS[method]
        print(f"{method:<6} {plan.trajectory.duration:9.3f} {plan.stats.solve_s:8.3f} {plan.stats.wall_s:7.3f} "
              f"{ratios[0]:6.3f} {ratios[1]:6.3f} {ratios[2]:6.3f}  {'OK  ' if check.ok else 'FAIL'}"
              f"   {tm:.2f} s / {tc:.2f} s")


if __name__ == "__main__":
    main()
