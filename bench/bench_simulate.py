"""The thesis's tracking experiments reproduced in software with `gcodetraj simulate`'s drive model.

    python bench/bench_simulate.py [sshape|butterfly|pocket ...]

sshape (ch. 3.5.5): the Pareto knee against linear reparameterisation on samples/sshape.ngc,
v 80, a 500, j 20000, t_max 6 s (`gcodetraj pareto samples/sshape.ngc --vmax 80 --amax 500
--jmax 20000 --tmax 6` and `... --reparam linear`), drive kp 10000 1/s^2, kd 200 1/s.
butterfly (ch. 4.5.4): exact mode (hull-guaranteed, N = 150) against the grid method STOTG on
bench/butterfly_sample.py, v 80, a 1000, j 20000, kp 7225, kd 170. Grid tables break the jerk
limit, so compile refuses them: the grid table is sampled here from api.planner("grid").
pocket (no thesis figure): coupled mode at tolerance 0.2 mm, exact mode and exact stop on
samples/pocket.ngc (v 80, a 500, j 10000), kp 10000, kd 200: motion time against contour error.

The two thesis studies are run with three drives: "thesis" (the [drive] defaults: PD on the
error with viscous friction compensation, 4 N of uncompensated Coulomb friction on 20 kg,
76.29 nm encoders, 0.2 ms sampling, linear interpolation of the 1 ms rows), "no-coulomb" (the
same without Coulomb friction: the thesis gives neither friction nor mass, and a constant
friction error Fc/(m kp) adds the same to both trajectories of a comparison) and "resonant"
(no Coulomb friction, a 25 Hz two-mass mode with 2 % damping, where jerk content excites
vibration of the tool). Printed:
the mean absolute and standard deviation of |following error| per axis (um), the reduction of
the method against its baseline beside the thesis's measured figures, the largest contour
error, the wall time of the planning and of the simulation.
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "bench"))

from butterfly_sample import butterfly_gcode  # noqa: E402

from gcodetraj import api  # noqa: E402
from gcodetraj.config import load_machine  # noqa: E402
from gcodetraj.emit.sample import sample  # noqa: E402
from gcodetraj.gcode.load import load_program  # noqa: E402

DRIVES = {"thesis": {}, "no-coulomb": {"coulomb": 0.0},
          "resonant": {"coulomb": 0.0, "resonance_hz": 25.0, "resonance_damping": 0.02}}
THESIS = {"sshape": {"x": -17.62, "y": -25.52}, "butterfly": {"x": -13.07, "y": -11.29}}


def _config(limits, gains, extra=None, **planner):
    drive = {"kp": gains[0], "kd": gains[1], **(extra or {})}
    v, a, j = limits
    return load_machine(None, {"limits": {"vmax": v, "amax": a, "jmax": j}, "planner": planner, "drive": drive})


def _simulate(program_path, table, name, config):
    t0 = time.perf_counter()
    run = api.simulate_program(str(program_path), table, config, table_path=name)
    return run, time.perf_counter() - t0


def _print_pair(study, cases, program_path, limits, gains):
    """cases: [(label, table, plan wall s)], the method first and its baseline second."""
    for drive, extra in DRIVES.items():
        config = _config(limits, gains, extra)
        stats = []
        for label, table, plan_s in cases:
            run, sim_s = _simulate(program_path, table, f"{label}.csv", config)
            fe, c = run.report["following_error"], run.report["contour_error"]
            stats.append(fe)
            print(f"  {drive:<10} {label:<15} motion {table.t[-1]:6.3f} s  |e| mean x {fe['x']['mean_abs_mm'] * 1e3:6.2f}"
                  f" y {fe['y']['mean_abs_mm'] * 1e3:6.2f} um  std x {fe['x']['std_abs_mm'] * 1e3:6.2f}"
                  f" y {fe['y']['std_abs_mm'] * 1e3:6.2f} um  max x {fe['x']['max_abs_mm'] * 1e3:6.2f}"
                  f" y {fe['y']['max_abs_mm'] * 1e3:6.2f} um  contour max {c['max_mm'] * 1e3:7.2f} um"
                  f"  plan {plan_s:5.1f} s  simulate {sim_s:4.2f} s ({run.report['ticks']} ticks)")
        method, base = stats
        red = {ax: 100 * (method[ax]["mean_abs_mm"] / base[ax]["mean_abs_mm"] - 1) for ax in ("x", "y")}
        sd = {ax: 100 * (method[ax]["std_abs_mm"] / base[ax]["std_abs_mm"] - 1) for ax in ("x", "y")}
        thesis = THESIS[study]
        print(f"  {drive:<10} {cases[0][0]} vs {cases[1][0]}: mean |e| x {red['x']:+.2f} %, y {red['y']:+.2f} %"
              f" (thesis x {thesis['x']:+.2f} %, y {thesis['y']:+.2f} %); std x {sd['x']:+.2f} %, y {sd['y']:+.2f} %")


def sshape() -> None:
    limits, gains = (80, 500, 20000), (10000.0, 200.0)
    print(f"== sshape: samples/sshape.ngc, v {limits[0]} a {limits[1]} j {limits[2]}, t_max 6 s; kp {gains[0]:g} kd {gains[1]:g}")
    path = REPO / "samples" / "sshape.ngc"
    config = _config(limits, gains)
    cases = []
    for label, reparam in (("pareto-knee", "bspline"), ("pareto-linear", "linear")):
        print(f"  $ gcodetraj pareto samples/sshape.ngc --vmax 80 --amax 500 --jmax 20000 --tmax 6"
              + (" --reparam linear" if reparam == "linear" else "") + f" -o {label}.csv")
        t0 = time.perf_counter()
        run = api.pareto_program(str(path), config, t_max=6.0, reparam=reparam)
        cases.append((label, run.table, time.perf_counter() - t0))
        print(f"    knee t_f {run.result.chosen.t_f:.4f} s, J {run.result.chosen.jerk_integral:.6g} mm^2/s^5")
    _print_pair("sshape", cases, path, limits, gains)


def butterfly() -> None:
    limits, gains = (80, 1000, 20000), (7225.0, 170.0)
    print(f"== butterfly: bench/butterfly_sample.py, N 150, v {limits[0]} a {limits[1]} j {limits[2]}; "
          f"kp {gains[0]:g} kd {gains[1]:g}")
    config = _config(limits, gains, exact_spans=150)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "butterfly.ngc"
        path.write_text(butterfly_gcode())
        t0 = time.perf_counter()
        hull = api.compile_program(str(path), config, mode="exact").table
        hull_s = time.perf_counter() - t0
        t0 = time.perf_counter()
        plan = api.planner("grid")(load_program(str(path)), config, None)
        grid = sample(plan.trajectory, config.planner.period, "butterfly.ngc")
        grid.meta["mode"] = "grid"
        grid_s = time.perf_counter() - t0
        print("  $ gcodetraj compile butterfly.ngc --mode exact --vmax 80 --amax 1000 --jmax 20000 --spans 150; "
              "grid: api.planner('grid') sampled (compile refuses it)")
        _print_pair("butterfly", [("exact-hull", hull, hull_s), ("grid-STOTG", grid, grid_s)], path, limits, gains)


def pocket() -> None:
    limits, gains = (80, 500, 10000), (10000.0, 200.0)
    print(f"== pocket: samples/pocket.ngc, v {limits[0]} a {limits[1]} j {limits[2]}; kp {gains[0]:g} kd {gains[1]:g}")
    path = REPO / "samples" / "pocket.ngc"
    config = _config(limits, gains, tolerance=0.2)
    for mode in ("coupled", "exact", "stop"):
        t0 = time.perf_counter()
        table = api.compile_program(str(path), config, mode=mode).table
        plan_s = time.perf_counter() - t0
        run, sim_s = _simulate(path, table, f"pocket-{mode}.csv", config)
        fe, c = run.report["following_error"], run.report["contour_error"]
        worst = c["worst_lines"][0]
        print(f"  {mode:<8} motion {table.t[-1]:7.3f} s  contour error: setpoints max {c['setpoints_max_mm'] * 1e3:7.2f} um,"
              f" simulated max {c['max_mm'] * 1e3:7.2f} um (line {worst['line']}) mean {c['mean_mm'] * 1e3:6.2f} um;"
              f" |e| mean x {fe['x']['mean_abs_mm'] * 1e3:6.2f} y {fe['y']['mean_abs_mm'] * 1e3:6.2f} um"
              f"  plan {plan_s:5.1f} s  simulate {sim_s:4.2f} s")


STUDIES = {"sshape": sshape, "butterfly": butterfly, "pocket": pocket}

if __name__ == "__main__":
    t_all = time.perf_counter()
    for study in sys.argv[1:] or list(STUDIES):
        STUDIES[study]()
    print(f"all studies: {time.perf_counter() - t_all:.1f} s wall")
