"""`gcodetraj pareto PROGRAM`: the time-jerk Pareto front along one smooth curve (thesis ch. 3)."""

from __future__ import annotations

import os

import click

from gcodetraj.cli import with_limits


@click.command(help="Time-jerk trade-off (thesis ch. 3) along PROGRAM: one smooth feed curve (a single G5.2 "
                    "NURBS block, used as it is) or a chain of G1 moves from the start point, whose via-points "
                    "(the start point and every G1 end) are fitted by a degree-5 B-spline (--fit). A degree-5 "
                    "B-spline u(t) with rest at both ends, hull-guaranteed axis limits and feed, NNC with divide "
                    "and conquer over omega in [0, 1]. Writes the knee (or --omega) as a setpoint table, the "
                    "front as CSV (omega,t_f,jerk_integral) and, with --report, every point as JSON. Nothing is "
                    "written unless the table passes the dense check (against the fitted curve, for a G1 chain; "
                    "the fit's deviation from the polyline is reported).")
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
@click.option("--fit", type=click.Choice(["interpolate", "approximate"]), default="interpolate", show_default=True,
              help="G1 chain: global interpolation (one control point a via-point) or least-squares approximation "
                   "with --fit-points control points (thesis ch. 2.2). Ignored for a NURBS block.")
@click.option("--fit-points", "fit_points", type=int, help="Control points of the approximation (6 .. via-points - 1).")
@click.option("--reparam", type=click.Choice(["bspline", "linear"]), default="bspline", show_default=True,
              help="u(t): the B-spline of this mode, or the baseline u = lambda t (thesis (3.35)-(3.36)) along the "
                   "via-points refitted with s' = s'' = 0 at both ends (G1 chains only; for comparison).")
@click.option("--period", type=float, help="Servo period, s (default 0.001).")
@click.option("--report", "report_path", type=click.Path(dir_okay=False), help="Write a JSON report here.")
@click.option("--plot", "plot_dir", type=click.Path(file_okay=False),
              help="Also draw the front (t_f against J, knee marked) as DIR/PROGRAMSTEM-pareto.png; needs matplotlib.")
@click.option("--baseline", "baseline_front", type=click.Path(dir_okay=False),
              help="With --plot: a front CSV (e.g. from --reparam linear) drawn beside this one.")
def pareto(program, output, front_path, omega, machine, vmax, amax, jmax, tol, start, tmax, n_ctrl, plimit,
           fit, fit_points, reparam, period, report_path, plot_dir, baseline_front):
    from gcodetraj.cli import _reported

    return _reported(_run)(program, output, front_path, omega, machine, vmax, amax, jmax, tol, start, tmax,
                           n_ctrl, plimit, fit, fit_points, reparam, period, report_path, plot_dir, baseline_front)


def _run(program_path, output, front_path, omega, machine, vmax, amax, jmax, tol, start, tmax, n_ctrl, plimit,
         fit, fit_points, reparam, period, report_path, plot_dir, baseline_front):
    from gcodetraj.api import verification_limits
    from gcodetraj.cli import _config
    from gcodetraj.emit.atomic import atomic_write
    from gcodetraj.emit.report import write_report
    from gcodetraj.emit.sample import sample
    from gcodetraj.emit.table_csv import write_csv
    from gcodetraj.errors import SourceSpot, VerificationError
    from gcodetraj.gcode.load import load_program
    from gcodetraj.plan.pareto import Limits, plan_pareto
    from gcodetraj.plan.pareto_path import pareto_curve
    from gcodetraj.plan.pieces import tolerance_of
    from gcodetraj.verify import verify_table

    if fit_points is not None and fit != "approximate":
        raise click.UsageError("--fit-points sets the control points of --fit approximate")
    config = _config(machine, vmax, amax, jmax, tol, period)
    program = load_program(program_path, start)
    curve = pareto_curve(program, program_path, fit, fit_points, end_rest=reparam == "linear")
    figure = None
    if plot_dir:  # fail before anything is written if matplotlib is missing or the baseline unreadable
        from gcodetraj.plot.front import front_figure, read_front
        baseline = read_front(baseline_front) if baseline_front else None
    elif baseline_front:
        raise click.UsageError("--baseline is drawn by --plot")
    lim = verification_limits(config)
    result = plan_pareto(curve.seg, Limits(lim.vmax, lim.amax, lim.jmax), tmax, omega, n_ctrl, plimit, reparam)
    table = sample(result.trajectory(curve.u_marks), config.planner.period, os.path.basename(program_path))
    check = verify_table(table, curve.program, lim, tolerance_of(config.planner))
    if not check.ok:
        bad = [c for c in check.checks if not c.ok]
        raise VerificationError("the chosen point's table failed the dense check, nothing was written:\n"
                                + "\n".join(f"  {c.name}: {c.where} {c.detail}" for c in bad), SourceSpot(program_path))
    stem = os.path.splitext(program_path)[0]
    output = output or stem + "-knee.csv"
    front_path = front_path or stem + "-front.csv"
    chosen = result.chosen
    table.meta.update({"mode": "pareto" if reparam == "bspline" else "pareto-linear", "omega": chosen.omega,
                       "knee": chosen is result.knee, "tolerance_mm": config.planner.tolerance})
    if plot_dir:
        figure = front_figure(result, os.path.basename(program_path), baseline, baseline_front)
    with atomic_write(front_path) as f:
        f.write("omega,t_f,jerk_integral\n")
        for q in result.points:
            f.write(f"{q.omega!r},{q.t_f!r},{q.jerk_integral!r}\n")
    write_csv(table, output)
    if report_path:
        write_report(_report(program_path, config, result, table, check, curve.fit), report_path)
    if figure is not None:
        from gcodetraj.plot.save import save_figures

        save_figures({"pareto": figure}, plot_dir, os.path.splitext(os.path.basename(program_path))[0], "png")
    if curve.fit:
        f = curve.fit
        click.echo(f"{os.path.basename(program_path)}: {f['method']} fit of {f['via_points']} via-points, "
                   f"{f['n_ctrl']} control points; max deviation from the G1 polyline {f['max_deviation_mm']:.4g} mm",
                   err=True)
    click.echo(f"{os.path.basename(program_path)}: {'linear u = lambda t, ' if reparam == 'linear' else ''}"
               f"front of {len(result.points)} points, "
               f"t_f {result.points[0].t_f:.4f}..{result.points[-1].t_f:.4f} s; "
               f"{'knee' if chosen is result.knee else 'chosen'} omega {chosen.omega:.4f}: t_f {chosen.t_f:.4f} s, "
               f"J {chosen.jerk_integral:.6g} mm^2/s^5; {result.stats['nlp_solves']} NLP solves, "
               f"{result.stats['wall_time_s']:.1f} s", err=True)


def _report(program_path, config, result, table, check, fit) -> dict:
    import numpy as np

    from gcodetraj.api import verification_limits

    lim = verification_limits(config)
    st = result.stats
    return {
        "format": "gcodetraj-pareto-report-1",
        "source": os.path.basename(program_path),
        "reparam": st["reparam"],
        "segment": {"kind": result.seg.kind, "line": result.seg.line, "length_mm": result.seg.length},
        "fit": fit,
        "path_derivative_bounds": result.bounds.tolist(),
        "limits": {"vmax": list(config.limits.vmax), "amax": list(config.limits.amax),
                   "jmax": list(config.limits.jmax), "feed_mm_s": float(result.seg.feed)},
        "t_max_s": result.t_max,
        "utopia": list(st["utopia"]), "nadir": list(st["nadir"]),
        "knee": result.knee.to_json(result.normalised(result.knee)),
        "chosen": result.chosen.to_json(result.normalised(result.chosen)),
        "points": [q.to_json(result.normalised(q)) for q in result.points],
        "solver": {k: st[k] for k in ("nlp_solves", "resolves", "failed", "dropped_dominated", "n_ctrl", "degree",
                                      "p_limit", "n_spans") if k in st},
        **({"lambda": st["lambda"]} if "lambda" in st else {"chosen_span_bounds": st["chosen_span_bounds"]}),
        "motion_time_s": float(table.t[-1]),
        "max_ratio": {"v": (np.max(np.abs(table.v), axis=0) / lim.vmax).tolist(),
                      "a": (np.max(np.abs(table.a), axis=0) / lim.amax).tolist(),
                      "j": (np.max(np.abs(table.j), axis=0) / lim.jmax).tolist()},
        "verify": {c.name: {"ok": c.ok, "worst_ratio": c.worst_ratio, "where": c.where} for c in check.checks},
        "period_s": config.planner.period,
    }
