"""`gcodetraj verify PROGRAM TABLE`: the independent dense check of a table."""

from __future__ import annotations

import sys

import click

from gcodetraj.cli.common import machine_config, reported, with_gcode_options, with_limits


@click.command(short_help="Check a table against its program and limits.",
               help="Check TABLE against PROGRAM and the limits, from the table's numbers alone. "
                    "Without --machine or limit flags, the limits and tolerances the table's header "
                    "records are used; likewise its --start, and how the program was read "
                    "(--block-delete, --tool-table, --subroutine-path).")
@click.argument("program", type=click.Path())
@click.argument("table", type=click.Path())
@with_limits
@with_gcode_options
@reported
def verify(program, table, machine, vmax, amax, jmax, tol, start, block_delete, tool_table, subroutine_path):
    from gcodetraj.api import verify_program

    config = machine_config(machine, vmax, amax, jmax, tol, block_delete=block_delete, tool_table=tool_table,
                            subroutine_path=subroutine_path)
    limits_given = machine is not None or any(x is not None for x in (vmax, amax, jmax, tol))
    gcode_given = machine is not None or block_delete is not None or tool_table or subroutine_path
    if click.get_current_context().get_parameter_source("start") is click.core.ParameterSource.DEFAULT:
        start = None  # the table's own
    result = verify_program(program, table, config if limits_given else None, start,
                            config.gcode_options() if gcode_given else None)
    click.echo(result.summary())
    sys.exit(0 if result.ok else 1)
