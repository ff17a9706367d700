"""`gcodetraj compile PROGRAM...`: plan, check and write setpoint tables, one program or a batch."""

from __future__ import annotations

import sys
import time

import click

from gcodetraj.cli.common import DEFAULTS_HELP, machine_config, reported, with_gcode_options, with_limits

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
same files at the same paths). One program with --jobs/--scheduler: its runs between
programmed stops (M0 M1 M2 M6 G4 G61.1) are planned in parallel, same table bytes.
A failing program is reported and the others go on; a summary table (program, motion
time, wall time, verdict) ends the run; exit code 1 if any failed. Tables are
byte-identical whatever N or the scheduler (reports differ only in wall_time_s).

\b
Any length: the table is sampled, checked and written in chunks. The output folder must
exist (checked before planning), the file system must have room for the table (checked
before writing); --dry-run prints motion time, rows and each format's size instead.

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


@click.command(short_help="Plan programs and write checked setpoint tables.", help=COMPILE_HELP)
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
@click.option("--dry-run", is_flag=True, help="Plan, then print motion time, rows and each format's size; write nothing.")
@click.option("--quiet", "-q", is_flag=True, help="No progress bar and no summary line (errors still print).")
@reported
def compile(programs, output, machine, vmax, amax, jmax, tol, start, block_delete, tool_table,
            subroutine_path, period, fmt, columns, report_path, workers, scheduler, mode, spans, dry_run, quiet):
    from gcodetraj.batch import BatchUsageError, plan_jobs, run_batch, summary_table
    from gcodetraj.progress import progress_bar, wanted

    if fmt is None:  # -o part.npz means an NPZ table, as verify reads it
        fmt = "npz" if output and output.lower().endswith(".npz") else "csv"
    if fmt == "npz" and output == "-":
        raise click.UsageError("npz output cannot go to standard output; give -o FILE.npz")
    if columns is not None and fmt != "halstreamer":
        raise click.UsageError("--columns goes with --format halstreamer")
    if scheduler and output == "-" and len(programs) > 1:
        raise click.UsageError("-o - (standard output) cannot be used with --scheduler")
    config = machine_config(machine, vmax, amax, jmax, tol, period, spans, block_delete, tool_table,
                            subroutine_path)
    try:
        jobs = plan_jobs(list(programs), output, report_path, fmt, columns or ("x", "y", "z"), mode, machine, dry_run)
    except BatchUsageError as e:
        raise click.UsageError(str(e)) from None
    bar = wanted(quiet)
    parallel = len(jobs) > 1 and (scheduler or workers > 1)
    t0 = time.perf_counter()
    with progress_bar("programs", "programs", bar and parallel, total=len(jobs)) as tick:
        count = [0]

        def done(outcome):
            if dry_run or not (quiet and outcome.ok):  # -q: errors only (a dry run's sizes are its output)
                click.echo(outcome.message, err=True)
            count[0] += 1
            if tick:
                tick(count[0], len(jobs))

        per_program = None if parallel or not bar else (lambda job: progress_bar(job.program, "pieces"))
        outcomes = run_batch(jobs, config, start, workers, scheduler, done, per_program)
    if len(outcomes) > 1:
        click.echo(summary_table(outcomes, time.perf_counter() - t0))
    sys.exit(0 if all(o.ok for o in outcomes) else 1)
