"""`gcodetraj verify PROGRAM TABLE`: the independent dense check of a table."""

from __future__ import annotations

import sys

import click

from gcodetraj.cli.common import machine_config, reported, with_gcode_options, with_limits


@click.command(short_help="Check a table against its program and limits.", help="Check TABLE against PROGRAM and the limits, from the table's numbers alone.")
@click.argument("program", type=click.Path())
@click.argument("table", type=click.Path())
@with_limits
@with_gcode_options
@reported
def verify(program, table, machine, vmax, amax, jmax, tol, start, block_delete, tool_table, subroutine_path):
    from gcodetraj.api import verify_program

    config = machine_config(machine, vmax, amax, jmax, tol, block_delete=block_delete, tool_table=tool_table,
                            subroutine_path=subroutine_path)
    result = verify_program(program, table, config, start)
    click.echo(result.summary())
    sys.exit(0 if result.ok else 1)
