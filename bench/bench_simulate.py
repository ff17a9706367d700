"""The thesis's tracking experiments reproduced in software with `gcodetraj simulate`'s drive model.

    python bench/bench_simulate.py [sshape|butterfly|pocket ...]

sshape (ch. 3.5.5): the Pareto knee against linear reparameterisation on samples/sshape.ngc,
v 80, a 500, j 20000, t_max 6 s (`gcodetraj pareto samples/sshape.ngc --vmax 80 --amax 500
--jmax 20000 --tmax 6` and `... --reparam linear`), drive kp 10000 1/s^2, kd 200 1/s; and the
B-spline front's point nearest the linear knee's motion time (equal speed, lower jerk).
butterfly (ch. 4.5.4): exact mode (hull-guaranteed, N = 150) against the grid method STOTG on
bench/butterfly_sample.py, v 80, a 1000, j 20000, kp 7225, kd 170. Grid tables break the jerk
limit, so compile refuses them: the grid table is sampled here from api.planner("grid").
pocket (no thesis figure): coupled mode at tolerance 0.2 mm (and 0.02), exact mode and exact stop on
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
from dataclasses import replace
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "bench"))

from butterfly_sample import butterfly_gcode  # noqa: E402

from gcodetraj import api  # noqa: E402
from gcodetraj.config import load_machine  # noqa: E402
from gcodetraj.emit.sample import sample  # noqa: E402
from gcodetraj.gcode.load import load_program  # noqa: E402
from gcodetraj.plan.pareto_path import pareto_curve  # noqa: E402

DRIVES = {"thesis": {}, "no-coulomb": {"coulomb": 0.0},
          "resonant": {"coulomb": 0.0, "resonance_hz": 25.0, "resonance_damping": 0.02}}
THESIS = {"sshape": {"x": -17.62, "y": -25.52}, "butterfly": {"x": -13.07, "y": -11.29}}
# Why ours may differ from the thesis's measurements, printed after each comparison.
NOTES = {
    "sshape": "A PD loop on a mass lags by about a/kp - kd j/kp^2: mean |e| follows the acceleration profile and "
              "the constant Fc/(m kp) of uncompensated Coulomb friction, jerk matters only through a resonance. Our "
              "linear knee is ~25 % slower than our B-spline knee (the thesis's ~3 %), so the knees are not at equal "
              "speed; the 'same-t' point compares equal motion times. The S-shape coordinates are our reconstruction.",
    "butterfly": "Ours is 6 % slower than the grid method (the thesis's 12 %), so both tables ask for similar "
                 "accelerations; the grid table's jerk peaks (5x its limit) raise the lag where they occur. The "
                 "butterfly geometry and the drive's mass and friction are ours.",
}


def _config(limits, gains, extra=None, **planner):
    drive = {"kp": gains[0], "kd": gains[1], **(extra or {})}
    v, a, j = limits
    return load_machine(None, {"limits": {"vmax": v, "amax": a, "jmax": j}, "planner": planner, "drive": drive})


def _simulate(program_path, table, name, config):
    t0 = time.perf_counter()
    run = api.simulate_program(str(program_path), table, config, table_path=name)
    return run, time.perf_counter() - t0


def _print_cases(study, cases, program_path, limits, gains):
    """cases: [(label, table, plan wall s)], the baseline last; each other case is compared with it."""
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
        base = stats[-1]
        thesis = THESIS[study]
        for (label, _, _), method in zip(cases[:-1], stats[:-1]):
            red = {ax: 100 * (method[ax]["mean_abs_mm"] / base[ax]["mean_abs_mm"] - 1) for ax in ("x", "y")}
            sd = {ax: 100 * (method[ax]["std_abs_mm"] / base[ax]["std_abs_mm"] - 1) for ax in ("x", "y")}
            print(f"  {drive:<10} {label} vs {cases[-1][0]}: mean |e| x {red['x']:+.2f} %, y {red['y']:+.2f} %"
                  f" (thesis x {thesis['x']:+.2f} %, y {thesis['y']:+.2f} %); std x {sd['x']:+.2f} %, y {sd['y']:+.2f} %")
    print(f"  note: {NOTES[study]}")


def sshape() -> None:
    limits, gains = (80, 500, 20000), (10000.0, 200.0)
    print(f"== sshape: samples/sshape.ngc, v {limits[0]} a {limits[1]} j {limits[2]}, t_max 6 s; kp {gains[0]:g} kd {gains[1]:g}")
    path = REPO / "samples" / "sshape.ngc"
    config = _config(limits, gains)
    runs = {}
    for label, reparam in (("pareto-knee", "bspline"), ("pareto-linear", "linear")):
        print("  $ gcodetraj pareto samples/sshape.ngc --path fit --vmax 80 --amax 500 --jmax 20000 --tmax 6"
              + (" --reparam linear" if reparam == "linear" else "") + f" -o {label}.csv")
        t0 = time.perf_counter()
        runs[label] = (api.pareto_program(str(path), config, t_max=6.0, reparam=reparam, follow="fit"), time.perf_counter() - t0)
        print(f"    knee t_f {runs[label][0].result.chosen.t_f:.4f} s, J {runs[label][0].result.chosen.jerk_integral:.6g} mm^2/s^5")
    # the B-spline front's point nearest the linear knee's motion time: the same speed, other smoothness
    knee, linear = runs["pareto-knee"][0], runs["pareto-linear"][0]
    same = min(knee.result.points, key=lambda q: abs(q.t_f - linear.result.chosen.t_f))
    u_marks = pareto_curve(load_program(str(path)), str(path)).u_marks
    equal = sample(replace(knee.result, chosen=same).trajectory(u_marks), config.planner.period, "sshape.ngc")
    equal.meta.update({k: v for k, v in knee.table.meta.items() if k in ("mode", "path", "fit", "fit_points",
                                                                         "fit_end_rest")})
    print(f"    B-spline front point at the linear knee's time: omega {same.omega:.4f}, t_f {same.t_f:.4f} s, "
          f"J {same.jerk_integral:.6g} mm^2/s^5 (--omega {same.omega:.4f})")
    _print_cases("sshape", [("pareto-knee", knee.table, runs["pareto-knee"][1]), ("pareto-same-t", equal, 0.0),
                            ("pareto-linear", linear.table, runs["pareto-linear"][1])], path, limits, gains)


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
        _print_cases("butterfly", [("exact-hull", hull, hull_s), ("grid-STOTG", grid, grid_s)], path, limits, gains)


def pocket() -> None:
    limits, gains = (80, 500, 10000), (10000.0, 200.0)
    print(f"== pocket: samples/pocket.ngc, v {limits[0]} a {limits[1]} j {limits[2]}; kp {gains[0]:g} kd {gains[1]:g}")
    path = REPO / "samples" / "pocket.ngc"
    for mode, tol in (("coupled", 0.2), ("coupled", 0.02), ("exact", 0.2), ("stop", 0.2)):
        t0 = time.perf_counter()
        config = _config(limits, gains, tolerance=tol)
        table = api.compile_program(str(path), config, mode=mode).table
        plan_s = time.perf_counter() - t0
        run, sim_s = _simulate(path, table, f"pocket-{mode}.csv", config)
        fe, c = run.report["following_error"], run.report["contour_error"]
        worst = c["worst_lines"][0]
        print(f"  {mode:<8} tol {tol:<4g} motion {table.t[-1]:7.3f} s  contour error: setpoints max {c['setpoints_max_mm'] * 1e3:7.2f} um,"
              f" simulated max {c['max_mm'] * 1e3:7.2f} um (line {worst['line']}) mean {c['mean_mm'] * 1e3:6.2f} um;"
              f" |e| mean x {fe['x']['mean_abs_mm'] * 1e3:6.2f} y {fe['y']['mean_abs_mm'] * 1e3:6.2f} um"
              f"  plan {plan_s:5.1f} s  simulate {sim_s:4.2f} s")


STUDIES = {"sshape": sshape, "butterfly": butterfly, "pocket": pocket}

if __name__ == "__main__":
    t_all = time.perf_counter()
    for study in sys.argv[1:] or list(STUDIES):
        STUDIES[study]()
    print(f"all studies: {time.perf_counter() - t_all:.1f} s wall")
