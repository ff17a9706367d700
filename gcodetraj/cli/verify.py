"""`gcodetraj verify PROGRAM TABLE`: the independent dense check of a table."""

from __future__ import annotations

import sys

import click

from gcodetraj.cli.common import machine_config, reported, with_limits


@click.command(help="Check TABLE against PROGRAM and the limits, from the table's numbers alone. "
                    "Without --machine or limit flags, the limits and tolerances the table's header "
                    "records are used (and its --start without --start).")
@click.argument("program", type=click.Path())
@click.argument("table", type=click.Path())
@with_limits
@reported
def verify(program, table, machine, vmax, amax, jmax, tol, start):
    from gcodetraj.api import verify_program

    given = machine is not None or any(x is not None for x in (vmax, amax, jmax, tol))
    config = machine_config(machine, vmax, amax, jmax, tol) if given else None
    if click.get_current_context().get_parameter_source("start") is click.core.ParameterSource.DEFAULT:
        start = None  # the table's own
    result = verify_program(program, table, config, start)
    click.echo(result.summary())
    sys.exit(0 if result.ok else 1)
