"""The command line: check, parse, compile, verify.

Exit codes: 0 ok, 1 bad input or a failed check, 2 usage. Heavy modules (casadi, the planner)
are imported inside the commands that need them, so that check and parse start fast.
"""

from __future__ import annotations

import functools
import json
import os
import sys

import click

from gcodetraj import __version__
from gcodetraj.errors import GcodetrajError

DEFAULTS_HELP = (
    "Defaults: vmax 80, amax 500, jmax 10000 per axis (mm/s, mm/s^2, mm/s^3), tolerance 0.2 mm, "
    "rapid tolerance 0.5 mm, servo period 0.001 s. A machine file (TOML) sets them; flags override it."
)


def _reported(fn):
    """Run a command; a GcodetrajError becomes its message on stderr and exit code 1."""

    @functools.wraps(fn)
    def run(*args, **kwargs):
        try:
            return fn(*args, **kwargs)
        except GcodetrajError as e:
            click.echo(str(e), err=True)
            sys.exit(e.exit_code)
        except KeyboardInterrupt:
            click.echo("interrupted", err=True)
            sys.exit(130)
        except Exception as e:  # a bug of ours: say so plainly, no traceback
            if os.environ.get("GCODETRAJ_DEBUG"):
                raise
            click.echo(f"internal error: {type(e).__name__}: {e} (set GCODETRAJ_DEBUG=1 for a traceback)", err=True)
            sys.exit(1)

    return run


def _triple(ctx, param, value):
    if value is None:
        return None
    try:
        parts = [float(v) for v in value.split(",")]
    except ValueError:
        raise click.BadParameter(f"expected a number or X,Y,Z numbers, got {value!r}") from None
    if len(parts) not in (1, 3):
        raise click.BadParameter(f"expected 1 or 3 comma-separated numbers, got {len(parts)}")
    return parts if len(parts) == 3 else parts * 3


def _start(ctx, param, value):
    if value is None:
        return (0.0, 0.0, 0.0)
    parts = _triple(ctx, param, value)
    if len(set(value.split(","))) and len(value.split(",")) != 3:
        raise click.BadParameter("expected X,Y,Z")
    return tuple(parts)


limit_options = [
    click.option("--machine", "machine", type=click.Path(dir_okay=False), help="Machine file (TOML)."),
    click.option("--vmax", callback=_triple, help="Velocity limit, mm/s: V or VX,VY,VZ."),
    click.option("--amax", callback=_triple, help="Acceleration limit, mm/s^2: A or AX,AY,AZ."),
    click.option("--jmax", callback=_triple, help="Jerk limit, mm/s^3: J or JX,JY,JZ."),
    click.option("--tol", type=float, help="Default blending tolerance, mm (G64 P overrides it per block)."),
    click.option("--start", callback=_start, help="Machine position at program start, X,Y,Z in mm (default 0,0,0)."),
]


def with_limits(fn):
    for opt in reversed(limit_options):
        fn = opt(fn)
    return fn


def _config(machine, vmax, amax, jmax, tol, period=None):
    from gcodetraj.config import load_machine

    return load_machine(machine, {"limits": {"vmax": vmax, "amax": amax, "jmax": jmax},
                                  "planner": {"tolerance": tol, "period": period}})


@click.group(help="Compile CNC G-code into time-optimal, jerk-limited setpoint tables.\n\n" + DEFAULTS_HELP)
@click.version_option(__version__, prog_name="gcodetraj")
def main():
    pass


@main.command(help="Parse and interpret PROGRAM; report every error as FILE:LINE:COL.")
@click.argument("program", type=click.Path())
@click.option("--start", callback=_start, help="Machine position at program start, X,Y,Z (mm).")
@_reported
def check(program, start):
    from gcodetraj.gcode.load import load_program

    prog = load_program(program, start)
    click.echo(f"{program}: ok, {len(prog.segments)} motion segments")


@main.command(help="Print the interpreted segments of PROGRAM (mm, radians).")
@click.argument("program", type=click.Path())
@click.option("--format", "fmt", type=click.Choice(["jsonl", "text"]), default="jsonl", show_default=True)
@click.option("--start", callback=_start, help="Machine position at program start, X,Y,Z (mm).")
@_reported
def parse(program, fmt, start):
    from gcodetraj.gcode.load import load_program
    from gcodetraj.geometry.records import item_record

    prog = load_program(program, start)
    out = click.get_text_stream("stdout")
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


@main.command(help="Plan PROGRAM and write its setpoint table.\n\n" + DEFAULTS_HELP)
@click.argument("program", type=click.Path())
@click.option("-o", "output", help="Output table (default: PROGRAM with .csv/.npz; '-' = stdout).")
@with_limits
@click.option("--period", type=float, help="Servo period, s (default 0.001).")
@click.option("--format", "fmt", type=click.Choice(["csv", "npz"]), default="csv", show_default=True)
@click.option("--report", "report_path", type=click.Path(dir_okay=False), help="Write a JSON report here.")
@_reported
def compile(program, output, machine, vmax, amax, jmax, tol, start, period, fmt, report_path):
    from gcodetraj.api import compile_program, write_outputs

    config = _config(machine, vmax, amax, jmax, tol, period)
    result = compile_program(program, config, start)
    if output is None:
        output = os.path.splitext(program)[0] + "." + fmt
    write_outputs(result, output, fmt, report_path)
    click.echo(result.summary(), err=True)


@main.command(help="Check TABLE against PROGRAM and the limits, from the table's numbers alone.")
@click.argument("program", type=click.Path())
@click.argument("table", type=click.Path())
@with_limits
@_reported
def verify(program, table, machine, vmax, amax, jmax, tol, start):
    from gcodetraj.api import verify_file

    config = _config(machine, vmax, amax, jmax, tol)
    result = verify_file(program, table, config, start)
    click.echo(result.summary())
    sys.exit(0 if result.ok else 1)
