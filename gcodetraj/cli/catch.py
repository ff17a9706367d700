"""`gcodetraj catch SPEC.toml`: a reduced-impact catching trajectory for a planar 3-link arm."""

from __future__ import annotations

import os

import click

from gcodetraj.cli.common import reported
from gcodetraj.config import PERIOD_RANGE


@click.command(short_help="Plan a reduced-impact catch for a 3-link arm.", help="Plan a reduced-impact catch (thesis 5.4) from SPEC (TOML) and write its joint table.")
@click.argument("spec", type=click.Path(dir_okay=False))
@click.option("-o", "output", help="Output table (default: SPEC with .csv; '-' = stdout).")
@click.option("--report", "report_path", type=click.Path(dir_okay=False), help="Write a JSON report here.")
@click.option("--period", type=click.FloatRange(*PERIOD_RANGE), default=0.001, show_default=True,
              help="Table period, s.")
@reported
def catch(spec, output, report_path, period):
    from gcodetraj.api import catch_program, write_catch_outputs

    run = catch_program(spec, period)
    write_catch_outputs(run, output or os.path.splitext(spec)[0] + ".csv", report_path)
    click.echo(run.summary(), err=True)
