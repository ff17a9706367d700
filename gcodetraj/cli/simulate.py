"""`gcodetraj simulate PROGRAM TABLE`: how the machine's feed drives follow a setpoint table."""

from __future__ import annotations

import os

import click

from gcodetraj.cli.common import machine_config, reported, start_option


@click.command(short_help="How the feed drives will follow a table.", help="Simulate the feed drives of the machine file's [drive] section (default: the thesis's "
                    "PD loop, kp 10000 1/s^2, kd 200 1/s, viscous friction compensation, 76.29 nm encoders, "
                    "0.2 ms sampling, setpoints linearly interpolated between rows) following TABLE, a setpoint "
                    "table of PROGRAM. Writes the actual positions (t, x, y, z, following error per axis, "
                    "contour error against the programmed geometry) as CSV, and with --report the per-axis mean "
                    "absolute, standard deviation and maximum following error and the worst lines of contour "
                    "error as JSON. Refuses a table of another program and unstable gains.")
@click.argument("program", type=click.Path())
@click.argument("table", type=click.Path())
@click.option("-o", "output", help="Actual positions CSV (default TABLESTEM-actual.csv beside the table; '-' = stdout).")
@click.option("--report", "report_path", type=click.Path(dir_okay=False), help="Write a JSON report here.")
@click.option("--plot", "plot_dir", type=click.Path(file_okay=False),
              help="Also draw DIR/TABLESTEM-tracking.png (planned and actual path, zoomed at the worst corners) "
                   "and DIR/TABLESTEM-following.png (following and contour error against time); needs matplotlib.")
@click.option("--machine", "machine", type=click.Path(dir_okay=False), help="Machine file (TOML) with the [drive] section.")
@click.option("--tol", type=click.FloatRange(min=0.0, min_open=True),
              help="Default tolerance the table was planned with, mm (default: its tolerance_mm header).")
@start_option
@reported
def simulate(program, table, output, report_path, plot_dir, machine, tol, start):
    from gcodetraj.api import simulate_program, write_simulation_outputs

    config = machine_config(machine)
    run = simulate_program(program, table, config, start, tolerance=tol, machine_path=machine)
    output = output or os.path.splitext(table)[0] + "-actual.csv"
    for path in write_simulation_outputs(run, output, report_path, plot_dir):
        click.echo(path, err=True)
    click.echo(run.summary(), err=True)
