"""`gcodetraj parse PROGRAM`: the interpreted segments, as JSON lines or text."""

from __future__ import annotations

import json
import sys

import click

from gcodetraj.cli.common import echo_notes, machine_config, reported, start_option, with_program_options


@click.command(short_help="Print a program's interpreted segments.", help="Print the interpreted segments of PROGRAM (mm, radians).")
@click.argument("program", type=click.Path())
@click.option("--format", "fmt", type=click.Choice(["jsonl", "text"]), default="jsonl", show_default=True)
@start_option
@with_program_options
@reported
def parse(program, fmt, start, machine, block_delete, tool_table, subroutine_path):
    from gcodetraj.gcode.load import load_program
    from gcodetraj.geometry.records import item_record

    config = machine_config(machine, block_delete=block_delete, tool_table=tool_table, subroutine_path=subroutine_path)
    prog = load_program(program, start, config.gcode_options())
    echo_notes(prog)
    out = sys.stdout
    for item in prog.items:
        rec = item_record(item)
        if rec is None:
            continue
        if fmt == "jsonl":
            out.write(json.dumps(rec, separators=(",", ":")) + "\n")
        else:
            extra = {k: v for k, v in rec.items() if k not in ("line", "kind", "start", "end")}
            ends = ""
            if "start" in rec:
                ends = " " + " -> ".join(",".join(f"{c:.4f}" for c in rec[e]) for e in ("start", "end"))
            out.write(f"{rec['line']:>6} {rec['kind']:<7}{ends} {json.dumps(extra) if extra else ''}".rstrip() + "\n")
