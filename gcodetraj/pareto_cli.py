"""`gcodetraj pareto PROGRAM`: the time-jerk Pareto front along one smooth curve (thesis ch. 3)."""

from __future__ import annotations

import os

import click

from gcodetraj.cli import with_limits


@click.command(help="Time-jerk trade-off (thesis ch. 3) along PROGRAM, which must be one smooth feed curve "
                    "(e.g. a single G5.2 NURBS block): a degree-5 B-spline u(t) with rest at both ends, "
                    "hull-guaranteed axis limits and feed, NNC with divide and conquer over omega in [0, 1]. "
                    "Writes the knee (or --omega) as a setpoint table, the front as CSV "
                    "(omega,t_f,jerk_integral) and, with --report, every point as JSON. Nothing is written "
                    "unless the table passes the dense check.")
@click.argument("program", type=click.Path())
@click.option("-o", "output", help="Setpoint table of the knee (default PROGRAM-knee.csv; '-' = stdout).")
@click.option("--front", "front_path", type=click.Path(dir_okay=False), help="Pareto front CSV (default PROGRAM-front.csv).")
@click.option("--omega", type=click.FloatRange(0.0, 1.0), help="Write this NNC weight's point instead of the knee.")
@with_limits
@click.option("--tmax", type=click.FloatRange(min=0.0, min_open=True),
              help="Longest motion time, s: the minimum-jerk anchor (default 2 x the minimum time).")
@click.option("--ctrl", "n_ctrl", type=click.IntRange(min=7, max=60), default=16, show_default=True,
              help="Control points of u(t).")
@click.option("--plimit", type=click.FloatRange(min=0.0, min_open=True), default=0.01, show_default=True,
              help="Divide and conquer: a new point must move both normalised objectives by this much.")
@click.option("--period", type=float, help="Servo period, s (default 0.001).")
@click.option("--report", "report_path", type=click.Path(dir_okay=False), help="Write a JSON report here.")
def pareto(program, output, front_path, omega, machine, vmax, amax, jmax, tol, start, tmax, n_ctrl, plimit,
           period, report_path):
    from gcodetraj.cli import _reported

    return _reported(_run)(program, output, front_path, omega, machine, vmax, amax, jmax, tol, start, tmax,
                           n_ctrl, plimit, period, report_path)


def _run(program_path, output, front_path, omega, machine, vmax, amax, jmax, tol, start, tmax, n_ctrl, plimit,
         period, report_path):
    from gcodetraj.api import verification_limits
    from gcodetraj.cli import _config
    from gcodetraj.emit.atomic import atomic_write
    from gcodetraj.emit.report import write_report
    from gcodetraj.emit.sample import sample
    from gcodetraj.emit.table_csv import write_csv
    from gcodetraj.errors import SourceSpot, VerificationError
    from gcodetraj.gcode.load import load_program
    from gcodetraj.plan.pareto import Limits, plan_pareto, single_curve
    from gcodetraj.plan.pieces import tolerance_of
    from gcodetraj.verify import verify_table

    config = _config(machine, vmax, amax, jmax, tol, period)
    program = load_program(program_path, start)
    seg = single_curve(program, program_path)
    lim = verification_limits(config)
    result = plan_pareto(seg, Limits(lim.vmax, lim.amax, lim.jmax), tmax, omega, n_ctrl, plimit)
    table = sample(result.trajectory(), config.planner.period, os.path.basename(program_path))
    check = verify_table(table, program, lim, tolerance_of(config.planner))
    if not check.ok:
        bad = [c for c in check.checks if not c.ok]
        raise VerificationError("the chosen point's table failed the dense check, nothing was written:\n"
                                + "\n".join(f"  {c.name}: {c.where} {c.detail}" for c in bad), SourceSpot(program_path))
    stem = os.path.splitext(program_path)[0]
    output = output or stem + "-knee.csv"
    front_path = front_path or stem + "-front.csv"
    chosen = result.chosen
    table.meta.update({"mode": "pareto", "omega": chosen.omega, "knee": chosen is result.knee,
                       "tolerance_mm": config.planner.tolerance})
    with atomic_write(front_path) as f:
        f.write("omega,t_f,jerk_integral\n")
        for q in result.points:
            f.write(f"{q.omega!r},{q.t_f!r},{q.jerk_integral!r}\n")
    write_csv(table, output)
    if report_path:
        write_report(_report(program_path, config, result, table, check), report_path)
    click.echo(f"{os.path.basename(program_path)}: front of {len(result.points)} points, "
               f"t_f {result.points[0].t_f:.4f}..{result.points[-1].t_f:.4f} s; "
               f"{'knee' if chosen is result.knee else 'chosen'} omega {chosen.omega:.4f}: t_f {chosen.t_f:.4f} s, "
               f"J {chosen.jerk_integral:.6g} mm^2/s^5; {result.stats['nlp_solves']} NLP solves, "
               f"{result.stats['wall_time_s']:.1f} s", err=True)


def _report(program_path, config, result, table, check) -> dict:
    import numpy as np

    from gcodetraj.api import verification_limits

    lim = verification_limits(config)
    st = result.stats
    return {
        "format": "gcodetraj-pareto-report-1",
        "source": os.path.basename(program_path),
        "segment": {"kind": result.seg.kind, "line": result.seg.line, "length_mm": result.seg.length},
        "path_derivative_bounds": result.bounds.tolist(),
        "limits": {"vmax": list(config.limits.vmax), "amax": list(config.limits.amax),
                   "jmax": list(config.limits.jmax), "feed_mm_s": float(result.seg.feed)},
        "t_max_s": result.t_max,
        "utopia": list(st["utopia"]), "nadir": list(st["nadir"]),
        "knee": result.knee.to_json(result.normalised(result.knee)),
        "chosen": result.chosen.to_json(result.normalised(result.chosen)),
        "points": [q.to_json(result.normalised(q)) for q in result.points],
        "solver": {k: st[k] for k in ("nlp_solves", "failed", "dropped_dominated", "n_ctrl", "degree",
                                      "p_limit", "n_spans")},
        "motion_time_s": float(table.t[-1]),
        "max_ratio": {"v": (np.max(np.abs(table.v), axis=0) / lim.vmax).tolist(),
                      "a": (np.max(np.abs(table.a), axis=0) / lim.amax).tolist(),
                      "j": (np.max(np.abs(table.j), axis=0) / lim.jmax).tolist()},
        "verify": {c.name: {"ok": c.ok, "worst_ratio": c.worst_ratio, "where": c.where} for c in check.checks},
        "period_s": config.planner.period,
        "wall_time_s": st["wall_time_s"],
    }
