"""`gcodetraj check PROGRAM`: parse and interpret, every error as FILE:LINE:COL."""

from __future__ import annotations

import click

from gcodetraj.cli.common import reported, start_option


@click.command(short_help="Parse and interpret a program; list every error.", help="Parse and interpret PROGRAM; report every error as FILE:LINE:COL.")
@click.argument("program", type=click.Path())
@start_option
@reported
def check(program, start):
    from gcodetraj.gcode.load import load_program

    prog = load_program(program, start)
    click.echo(f"{program}: ok, {len(prog.segments)} motion segments")
