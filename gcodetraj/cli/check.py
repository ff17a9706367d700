"""`gcodetraj check PROGRAM`: parse and interpret, every error as FILE:LINE:COL."""

from __future__ import annotations

import click

from gcodetraj.cli.common import echo_notes, machine_config, reported, start_option, with_program_options


@click.command(short_help="Parse and interpret a program; list every error.", help="Parse and interpret PROGRAM; report every error as FILE:LINE:COL.")
@click.argument("program", type=click.Path())
@start_option
@with_program_options
@reported
def check(program, start, machine, block_delete, tool_table, subroutine_path):
    from gcodetraj.gcode.load import load_program

    config = machine_config(machine, block_delete=block_delete, tool_table=tool_table, subroutine_path=subroutine_path)
    prog = load_program(program, start, config.gcode_options())
    echo_notes(prog)
    click.echo(f"{program}: ok, {len(prog.segments)} motion segments")
