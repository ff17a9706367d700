"""`gcodetraj catch SPEC.toml`: a reduced-impact catching trajectory for a planar 3-link arm."""

from __future__ import annotations

import os

import click


@click.command(help="Plan a reduced-impact catch (thesis 5.4) from SPEC (TOML) and write its joint table.")
@click.argument("spec", type=click.Path(dir_okay=False))
@click.option("-o", "output", help="Output table (default: SPEC with .csv; '-' = stdout).")
@click.option("--report", "report_path", type=click.Path(dir_okay=False), help="Write a JSON report here.")
@click.option("--period", type=float, default=0.001, show_default=True, help="Table period, s.")
def catch(spec, output, report_path, period):
    # cli.py imports this module at its end, so its error wrapper is fetched at call time
    from gcodetraj.cli import _reported

    return _reported(_run)(spec, output, report_path, period)


def _run(spec_path, output, report_path, period):
    import math

    from gcodetraj.config import PERIOD_RANGE
    from gcodetraj.emit.joints_csv import write_joints_csv
    from gcodetraj.emit.report import write_report
    from gcodetraj.errors import ConfigError
    from gcodetraj.plan.catch import plan_catch
    from gcodetraj.plan.catch_spec import load_catch_spec

    lo, hi = PERIOD_RANGE
    if not (math.isfinite(period) and lo <= period <= hi):
        raise ConfigError(f"period = {period:g} s is out of range: expected {lo:g} <= period <= {hi:g} s")
    result = plan_catch(load_catch_spec(spec_path))
    t, cols = result.sample(period)
    result.verify(cols)  # nothing is written unless the dense check passes
    if output is None:
        output = os.path.splitext(spec_path)[0] + ".csv"
    meta = {"period_s": float(period), "catch_time_s": result.t_c, "decel_time_s": result.t_d,
            "source": os.path.basename(spec_path)}
    write_joints_csv(t, cols, meta, output)
    if report_path:
        report = result.report(cols)
        report["period_s"] = float(period)
        write_report(report, report_path)
    click.echo(result.summary(), err=True)
