"""`gcodetraj pareto PROGRAM`: the time-jerk Pareto front along one smooth curve (thesis ch. 3)."""

from __future__ import annotations

import os

import click

from gcodetraj.cli.common import machine_config, reported, with_limits


@click.command(short_help="The time-jerk Pareto front along one curve.", help="Time-jerk trade-off (thesis ch. 3) along PROGRAM: one smooth feed curve (a single G5.2 "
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
@click.option("--path", "follow", type=click.Choice(["moves", "fit"]), default="moves", show_default=True,
              help="G1 chain: moves = the programmed moves are the path, so the fitted curve must stay within "
                   "their tolerance (refused otherwise); fit = the via-points are the design intent: the table "
                   "follows the fitted curve, records it, and verify checks it against that curve.")
@click.option("--quiet", "-q", is_flag=True, help="No progress bar.")
@click.option("--period", type=float, help="Servo period, s (default 0.001).")
@click.option("--report", "report_path", type=click.Path(dir_okay=False), help="Write a JSON report here.")
@click.option("--plot", "plot_dir", type=click.Path(file_okay=False),
              help="Also draw the front (t_f against J, knee marked) as DIR/PROGRAMSTEM-pareto.png; needs matplotlib.")
@click.option("--baseline", "baseline_front", type=click.Path(dir_okay=False),
              help="With --plot: a front CSV (e.g. from --reparam linear) drawn beside this one.")
@reported
def pareto(program, output, front_path, omega, machine, vmax, amax, jmax, tol, start, tmax, n_ctrl, plimit,
           fit, fit_points, reparam, follow, quiet, period, report_path, plot_dir, baseline_front):
    from gcodetraj.api import pareto_program, write_pareto_outputs
    from gcodetraj.progress import progress_bar, wanted

    if fit_points is not None and fit != "approximate":
        raise click.UsageError("--fit-points sets the control points of --fit approximate")
    if baseline_front and not plot_dir:
        raise click.UsageError("--baseline is drawn by --plot")
    config = machine_config(machine, vmax, amax, jmax, tol, period)
    if plot_dir:  # fail before planning if matplotlib is missing or the baseline unreadable
        from gcodetraj.plot.front import front_figure, read_front

        baseline = read_front(baseline_front) if baseline_front else None
    with progress_bar(os.path.basename(program), "intervals", wanted(quiet)) as tick:
        run = pareto_program(program, config, start, fit=fit, fit_points=fit_points, reparam=reparam, t_max=tmax,
                             omega=omega, n_ctrl=n_ctrl, p_limit=plimit, follow=follow, progress=tick)
    stem = os.path.splitext(program)[0]
    figures = ({"pareto": front_figure(run.result, os.path.basename(program), baseline, baseline_front)}
               if plot_dir else None)
    write_pareto_outputs(run, output or stem + "-knee.csv", front_path or stem + "-front.csv", report_path,
                         figures, plot_dir)
    if not quiet:
        click.echo(run.summary(), err=True)
