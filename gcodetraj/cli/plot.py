"""`gcodetraj plot PROGRAM TABLE`: figures of a compiled table (or of a catch)."""

from __future__ import annotations

import click

from gcodetraj.cli.common import machine_config, reported, with_gcode_options, with_limits


@click.command(short_help="Draw a table against its program and limits.", help="Draw PROGRAM's geometry against the planned path of TABLE (with zooms on the three "
                   "corners of largest deviation and the tolerance band), and per-axis v, a, j against "
                   "time with the limits and the path speed against the feed. Writes TABLESTEM-path.FMT "
                   "and TABLESTEM-motion.FMT into DIR (default: the table's folder). The limits drawn are "
                   "those given here (flags, --machine), as for verify. Given a catch spec (SPEC.toml) and "
                   "its joint table from `gcodetraj catch`, writes TABLESTEM-joints.FMT (q, q', q'' with the "
                   "spec's limits) and TABLESTEM-arm.FMT (arm poses in the workspace) instead. Needs "
                   "matplotlib (gcodetraj[plot]).")
@click.argument("program", type=click.Path())
@click.argument("table", type=click.Path())
@click.option("-o", "outdir", type=click.Path(file_okay=False), help="Output directory.")
@click.option("--format", "fmt", type=click.Choice(["png", "svg"]), default="png", show_default=True)
@with_limits
@with_gcode_options
@reported
def plot(program, table, outdir, fmt, machine, vmax, amax, jmax, tol, start, block_delete, tool_table,
         subroutine_path):
    from gcodetraj.plot.render import render_plots

    config = machine_config(machine, vmax, amax, jmax, tol, block_delete=block_delete, tool_table=tool_table,
                            subroutine_path=subroutine_path)
    for path in render_plots(program, table, config, outdir, fmt, start):
        click.echo(path)
