"""The command line: check, parse, compile, verify.

Exit codes: 0 ok, 1 bad input or a failed check, 2 usage. Heavy modules (casadi, the planner)
are imported inside the commands that need them, so that check and parse start fast.
"""

from __future__ import annotations

import functools
import json
import os
import sys
import time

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
        except click.ClickException:  # usage errors: click prints them, exit code 2
            raise
        except BrokenPipeError:  # the reader went away (| head): nothing left to say
            sys.stderr.close()
            os._exit(0)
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


# ---- how programs are read (LinuxCNC's INI and tool table); [gcode] in the machine file
gcode_options = [
    click.option("--block-delete", is_flag=True, default=None,
                 help="Skip lines starting with '/' (LinuxCNC's block delete switch; off by default)."),
    click.option("--tool-table", type=click.Path(dir_okay=False),
                 help="LinuxCNC tool table (T1 P1 Z1.5 D0.25 ;comment, mm) for T, M6, G43 H, G10 L1."),
    click.option("--subroutine-path", multiple=True, type=click.Path(file_okay=False),
                 help="Folder where o<name> call finds name.ngc (repeatable; the program's own "
                      "folder is searched last)."),
]


def _gcode_overrides(block_delete, tool_table, subroutine_path) -> dict:
    return {"block_delete": block_delete,
            "tool_table": os.path.abspath(tool_table) if tool_table else None,
            "subroutine_path": tuple(os.path.abspath(p) for p in subroutine_path) or None}


def _config(machine, vmax, amax, jmax, tol, period=None, spans=None, block_delete=None,
            tool_table=None, subroutine_path=()):
    from gcodetraj.config import load_machine

    return load_machine(machine, {"limits": {"vmax": vmax, "amax": amax, "jmax": jmax},
                                  "planner": {"tolerance": tol, "period": period, "exact_spans": spans},
                                  "gcode": _gcode_overrides(block_delete, tool_table, subroutine_path)})


def _program_options(machine, block_delete, tool_table, subroutine_path):
    """check / parse: the [gcode] options of the machine file, flags over them."""
    from gcodetraj.config import load_machine

    config = load_machine(machine, {"gcode": _gcode_overrides(block_delete, tool_table, subroutine_path)})
    return config.gcode_options()


def with_gcode_options(fn):
    for opt in reversed(gcode_options):
        fn = opt(fn)
    return fn


def with_program_options(fn):
    fn = click.option("--machine", type=click.Path(dir_okay=False),
                      help="Machine file (TOML); its [gcode] table is read.")(fn)
    return with_gcode_options(fn)


def _echo_notes(program) -> None:
    for note in program.notes:
        click.echo(note, err=True)


@click.group(help="Compile CNC G-code into time-optimal, jerk-limited setpoint tables.\n\n" + DEFAULTS_HELP)
@click.version_option(__version__, prog_name="gcodetraj")
def main():
    pass


@main.command(help="Parse and interpret PROGRAM; report every error as FILE:LINE:COL.")
@click.argument("program", type=click.Path())
@click.option("--start", callback=_start, help="Machine position at program start, X,Y,Z (mm).")
@with_program_options
@_reported
def check(program, start, machine, block_delete, tool_table, subroutine_path):
    from gcodetraj.gcode.load import load_program

    options = _program_options(machine, block_delete, tool_table, subroutine_path)
    prog = load_program(program, start, options)
    _echo_notes(prog)
    click.echo(f"{program}: ok, {len(prog.segments)} motion segments")


@main.command(help="Print the interpreted segments of PROGRAM (mm, radians).")
@click.argument("program", type=click.Path())
@click.option("--format", "fmt", type=click.Choice(["jsonl", "text"]), default="jsonl", show_default=True)
@click.option("--start", callback=_start, help="Machine position at program start, X,Y,Z (mm).")
@with_program_options
@_reported
def parse(program, fmt, start, machine, block_delete, tool_table, subroutine_path):
    from gcodetraj.gcode.load import load_program
    from gcodetraj.geometry.records import item_record

    options = _program_options(machine, block_delete, tool_table, subroutine_path)
    prog = load_program(program, start, options)
    _echo_notes(prog)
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


COMPILE_HELP = """Plan each PROGRAM and write its setpoint table.

\b
Outputs:
  one PROGRAM     -o FILE (default PROGRAM.csv/.npz/.txt beside it; '-' = stdout),
                  --report FILE; an existing directory gets STEM.EXT / STEM.json.
  several         -o DIR and --report DIR are directories (made if missing) holding
                  STEM.EXT and STEM.json per program; without -o each table goes
                  beside its program. Two programs writing one file: usage error.

\b
Several programs run with --jobs N worker processes (1: in this process) or on a Dask
cluster (--scheduler tcp://HOST:PORT; needs gcodetraj[dask], and workers that see the
same files at the same paths). A failing program is reported and the others go on; a
summary table (program, motion time, wall time, verdict) ends the run; exit code 1 if
any failed. Tables are byte-identical whatever N or the scheduler (reports differ only in
wall_time_s).

\b
--format halstreamer writes LinuxCNC halstreamer input: one line per servo period, the
--columns (default x,y,z; also vx,vy,vz) separated by spaces, no header.

A progress bar (pieces done, pieces/s, time left) shows on stderr when it is a terminal;
--quiet hides it.

""" + DEFAULTS_HELP


def _columns(ctx, param, value):
    if value is None:
        return None
    from gcodetraj.emit.halstreamer import parse_columns

    try:
        return parse_columns(value)
    except ValueError as e:
        raise click.BadParameter(str(e)) from None


@main.command(help=COMPILE_HELP)
@click.argument("programs", metavar="PROGRAM...", nargs=-1, required=True, type=click.Path())
@click.option("-o", "output", help="Output table, or directory with several programs (see above).")
@with_limits
@with_gcode_options
@click.option("--period", type=float, help="Servo period, s (default 0.001).")
@click.option("--format", "fmt", type=click.Choice(["csv", "npz", "halstreamer"]),
              help="Table format (default: npz if -o ends in .npz, else csv).")
@click.option("--columns", callback=_columns, help="halstreamer columns, comma-separated: x,y,z,vx,vy,vz (default x,y,z).")
@click.option("--report", "report_path", type=click.Path(), help="Write a JSON report here (a directory with several programs).")
@click.option("--jobs", "-j", "workers", type=click.IntRange(min=1), default=1, show_default=True,
              help="Programs compiled in parallel (worker processes); 1 = in this process.")
@click.option("--scheduler", help="Run on a Dask cluster: tcp://HOST:PORT of its scheduler.")
@click.option("--mode", type=click.Choice(["coupled", "exact", "stop", "grid"]), default="coupled", show_default=True,
              help="Planner: coupled (reshape within the tolerance), exact (time-optimal along the unchanged "
                   "path, stopping only where the geometry needs it), stop (exact, with a stop after every "
                   "block: the exact-stop baseline), grid (the thesis's grid-only baseline, for comparison; "
                   "its tables fail verify).")
@click.option("--spans", type=int, help="exact/stop/grid: knot spans N per smooth piece, 4..400 "
                                        "(default: [planner] exact_spans, else from the piece's length and turning).")
@click.option("--quiet", "-q", is_flag=True, help="No progress bar.")
@_reported
def compile(programs, output, machine, vmax, amax, jmax, tol, start, block_delete, tool_table,
            subroutine_path, period, fmt, columns, report_path, workers, scheduler, mode, spans, quiet):
    from gcodetraj.batch import BatchUsageError, plan_jobs, run_batch, summary_table
    from gcodetraj.progress import progress_bar, wanted

    if fmt is None:  # -o part.npz means an NPZ table, as verify reads it
        fmt = "npz" if output and output.lower().endswith(".npz") else "csv"
    if columns is not None and fmt != "halstreamer":
        raise click.UsageError("--columns goes with --format halstreamer")
    if scheduler and output == "-":
        raise click.UsageError("-o - (standard output) cannot be used with --scheduler")
    config = _config(machine, vmax, amax, jmax, tol, period, spans, block_delete, tool_table,
                     subroutine_path)
    try:
        jobs = plan_jobs(list(programs), output, report_path, fmt, columns or ("x", "y", "z"), mode)
    except BatchUsageError as e:
        raise click.UsageError(str(e)) from None
    bar = wanted(quiet)
    parallel = len(jobs) > 1 and (scheduler or workers > 1)
    t0 = time.perf_counter()
    with progress_bar("programs", "programs", bar and parallel, total=len(jobs)) as tick:
        count = [0]

        def done(outcome):
            click.echo(outcome.message, err=True)
            count[0] += 1
            if tick:
                tick(count[0], len(jobs))

        per_program = None if parallel or not bar else (lambda job: progress_bar(job.program, "pieces"))
        outcomes = run_batch(jobs, config, start, workers, scheduler, done, per_program)
    if len(outcomes) > 1:
        click.echo(summary_table(outcomes, time.perf_counter() - t0))
    sys.exit(0 if all(o.ok for o in outcomes) else 1)


@main.command(help="Check TABLE against PROGRAM and the limits, from the table's numbers alone.")
@click.argument("program", type=click.Path())
@click.argument("table", type=click.Path())
@with_limits
@with_gcode_options
@_reported
def verify(program, table, machine, vmax, amax, jmax, tol, start, block_delete, tool_table,
           subroutine_path):
    from gcodetraj.api import verify_file

    config = _config(machine, vmax, amax, jmax, tol, None, None, block_delete, tool_table,
                     subroutine_path)
    result = verify_file(program, table, config, start)
    click.echo(result.summary())
    sys.exit(0 if result.ok else 1)


@main.command(help="Draw PROGRAM's geometry against the planned path of TABLE (with zooms on the three "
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
@_reported
def plot(program, table, outdir, fmt, machine, vmax, amax, jmax, tol, start):
    from gcodetraj.plot.render import render_plots

    config = _config(machine, vmax, amax, jmax, tol)
    for path in render_plots(program, table, config, outdir, fmt, start):
        click.echo(path)

from gcodetraj.catch_cli import catch  # noqa: E402
main.add_command(catch)

from gcodetraj.pareto_cli import pareto  # noqa: E402
main.add_command(pareto)
