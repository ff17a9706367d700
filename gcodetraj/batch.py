"""Compile many programs: in this process, on a local process pool, or on a Dask cluster.

    jobs = plan_jobs(["a.nc", "b.nc"], output_dir, report_dir, "csv")
    outcomes = run_batch(jobs, config, start, workers=2)          # or scheduler="tcp://host:8786"

Each program is compiled by ``run_job`` alone, wherever it runs, and writes its own files
(atomically), so a program's output bytes do not depend on the number of workers or on where
it ran. A failing program becomes a failed Outcome holding its ``file:line:col: error:``
message; the others go on. Output naming (``plan_jobs``):

- one PROGRAM: ``-o FILE`` and ``--report FILE`` are files (``-o -``: standard output); if
  one names an existing directory, the file goes into it as STEM.EXT / STEM.json;
- several PROGRAMs: ``-o DIR`` and ``--report DIR`` are directories (made if missing) that
  get STEM.EXT and STEM.json per program; where two programs share a file name, every program
  keeps its path below the folder they all share (a/part.EXT, b/part.EXT); without ``-o`` each
  table goes beside its program.
  Two programs that would write the same file are a usage error before anything runs.
"""

from __future__ import annotations

import contextlib
import os
import time
from dataclasses import dataclass

from gcodetraj.errors import GcodetrajError, SourceSpot
from gcodetraj.workers import dask_client, pool_context

EXTENSIONS = {"csv": ".csv", "npz": ".npz", "halstreamer": ".txt"}


class BatchUsageError(ValueError):
    """Inconsistent outputs for the programs given (the CLI turns it into exit code 2)."""


@dataclass(frozen=True)
class Job:
    program: str  # as the user wrote it: used in every message
    source: str  # absolute path that is read (workers may run elsewhere)
    output: str  # absolute path, or "-"
    report: str | None
    fmt: str = "csv"
    columns: tuple[str, ...] = ("x", "y", "z")
    mode: str = "coupled"  # planner mode, see gcodetraj.api.compile_program
    machine: str | None = None  # the machine file, as given (recorded in the table's header)
    dry_run: bool = False  # plan and print the table's size, write nothing


@dataclass(frozen=True)
class Outcome:
    program: str
    ok: bool
    motion_s: float | None
    wall_s: float
    message: str  # the summary line, or the error text


def _abs(path: str) -> str:
    return path if path == "-" else os.path.abspath(path)


def plan_jobs(programs, output, report, fmt="csv", columns=("x", "y", "z"), mode="coupled", machine=None,
              dry_run=False) -> list[Job]:
    """One Job per program with its table and report paths (rule in the module notes)."""
    ext = EXTENSIONS[fmt]
    several = len(programs) > 1
    names = [os.path.basename(p) for p in programs]
    if len(set(names)) < len(names):  # a library with subfolders: a/part.nc, b/part.nc
        base = os.path.commonpath([os.path.dirname(_abs(p)) for p in programs])
        names = [os.path.relpath(_abs(p), base) for p in programs]
    stems = {p: os.path.splitext(n)[0] for p, n in zip(programs, names)}
    stem = stems.__getitem__
    if several and output == "-":
        raise BatchUsageError("-o - (standard output) takes one program; give -o DIR for several")
    for flag, path in (("-o", output), ("--report", report)):
        if several and path and os.path.exists(path) and not os.path.isdir(path):
            raise BatchUsageError(f"with several programs {flag} must be a directory, and {path} is a file")
    jobs = []
    for prog in programs:
        if output is None:
            out = os.path.splitext(prog)[0] + ext
        elif several or os.path.isdir(output):
            out = os.path.join(output, stem(prog) + ext)
        else:
            out = output
        rep = None
        if report is not None:
            rep = os.path.join(report, stem(prog) + ".json") if several or os.path.isdir(report) else report
        jobs.append(Job(prog, _abs(prog), _abs(out), rep and _abs(rep), fmt, tuple(columns), mode, machine, dry_run))
    seen: dict[str, str] = {}
    for job in jobs:
        for path in (job.output, job.report):
            if path and path != "-":
                if path in seen:
                    raise BatchUsageError(f"{seen[path]} and {job.program} would both write {path}")
                seen[path] = job.program
    return jobs


def prepare_outputs(jobs: list[Job]) -> None:
    """Before any planning: make the output folders of several programs (-o DIR, --report
    DIR); then check that every output can be written. One program's folder must exist (a
    missing one is an error, as for cp, never made silently)."""
    from gcodetraj.emit.atomic import check_writable

    if len(jobs) > 1:
        folders = {os.path.dirname(p) for j in jobs for p in (j.output, j.report) if p and p != "-"}
        for folder in sorted(folders):
            try:
                os.makedirs(folder, exist_ok=True)
            except OSError as e:
                raise GcodetrajError(f"cannot make the folder: {e.strerror}", SourceSpot(folder)) from None
    for job in jobs:
        check_writable(job.output, "npz is a zip archive" if job.fmt == "npz" else None)
        if job.report:
            check_writable(job.report)


def run_job(job: Job, config, start=(0.0, 0.0, 0.0), progress=None, workers: int = 1,
            scheduler: str | None = None) -> Outcome:
    """Compile one program and write its files; every failure becomes a failed Outcome.
    ``workers`` > 1 or ``scheduler``: its runs between programmed stops are planned in parallel."""
    t0 = time.perf_counter()
    try:
        from gcodetraj.api import compile_to, dry_run_summary

        result = compile_to(job.source, config, job.output, job.fmt, columns=job.columns, report_path=job.report,
                            start=tuple(start), progress=progress, mode=job.mode, workers=workers,
                            scheduler=scheduler, dry_run=job.dry_run, machine=job.machine)
        motion = float(result.report["motion_time_s"])
        message = dry_run_summary(result) if job.dry_run else result.summary()
        if "split" in result.report and (workers > 1 or scheduler):
            message += f"\n{job.program}: {result.report['split']}"
        return Outcome(job.program, True, motion, time.perf_counter() - t0, message)
    except GcodetrajError as e:
        message = str(e).replace(job.source, job.program)
    except BrokenPipeError:  # -o - | head: the reader went away, a normal end (cli/common.py)
        raise
    except Exception as e:  # a bug of ours: one program fails, the batch goes on
        if os.environ.get("GCODETRAJ_DEBUG"):
            raise
        message = f"{job.program}: internal error: {type(e).__name__}: {e} (set GCODETRAJ_DEBUG=1 for a traceback)"
    return Outcome(job.program, False, None, time.perf_counter() - t0, message)


def _crashed(job: Job, e: BaseException) -> Outcome:
    return Outcome(job.program, False, None, 0.0, f"{job.program}: error: the worker failed: {type(e).__name__}: {e}")


def _local_pool(jobs, config, start, workers, done):
    from concurrent.futures import ProcessPoolExecutor, as_completed

    out: dict[int, Outcome] = {}
    with ProcessPoolExecutor(max_workers=min(workers, len(jobs)), mp_context=pool_context()) as pool:
        futures = {pool.submit(run_job, job, config, start): i for i, job in enumerate(jobs)}
        for fut in as_completed(futures):
            i = futures[fut]
            try:
                out[i] = fut.result()
            except Exception as e:  # the worker process died (killed, out of memory)
                out[i] = _crashed(jobs[i], e)
            done(out[i])
    return [out[i] for i in range(len(jobs))]


def _dask(jobs, config, start, scheduler, done):
    client = dask_client(scheduler)
    from dask.distributed import as_completed

    out: dict[int, Outcome] = {}
    try:
        futures = [client.submit(run_job, job, config, tuple(start), pure=False) for job in jobs]
        index = {f.key: i for i, f in enumerate(futures)}
        for fut in as_completed(futures):
            i = index[fut.key]
            try:
                out[i] = fut.result()
            except Exception as e:  # the task could not run (worker lost, gcodetraj missing there)
                out[i] = _crashed(jobs[i], e)
            done(out[i])
    finally:
        client.close()
    return [out[i] for i in range(len(jobs))]


def run_batch(jobs: list[Job], config, start=(0.0, 0.0, 0.0), workers: int = 1, scheduler: str | None = None,
              done=None, progress=None) -> list[Outcome]:
    """Run every job; returns the outcomes in the order of ``jobs``.

    ``workers`` 1 runs in this process (``progress(job)``, if given, is a context manager
    yielding that program's ``tick(done, total)``, see gcodetraj/progress.py); more uses a
    process pool; ``scheduler`` (``tcp://host:port``) sends the jobs to a Dask cluster whose
    workers see the same files at the same paths. With one program, the workers (or the
    cluster) plan its runs between programmed stops instead (plan/split.py).
    ``done(outcome)`` is called as each program finishes.
    """
    done = done or (lambda outcome: None)
    prepare_outputs(jobs)
    if scheduler and len(jobs) > 1:
        return _dask(jobs, config, start, scheduler, done)
    if workers > 1 and len(jobs) > 1:
        return _local_pool(jobs, config, start, workers, done)
    outcomes = []
    for job in jobs:  # one program with workers: its runs between stops go to them
        with progress(job) if progress else contextlib.nullcontext() as tick:
            outcomes.append(run_job(job, config, start, tick, workers, scheduler))
        done(outcomes[-1])
    return outcomes


def summary_table(outcomes: list[Outcome], wall_s: float | None = None) -> str:
    """program | motion time | wall time | verdict, then a totals line."""
    rows = [("program", "motion s", "wall s", "verdict")]
    for o in outcomes:
        rows.append((o.program, "-" if o.motion_s is None else f"{o.motion_s:.4f}", f"{o.wall_s:.2f}",
                     "ok" if o.ok else "FAILED"))
    width = [max(len(r[k]) for r in rows) for k in range(4)]
    lines = [f"{r[0]:<{width[0]}}  {r[1]:>{width[1]}}  {r[2]:>{width[2]}}  {r[3]}" for r in rows]
    lines.insert(1, "-" * len(lines[0]))
    failed = sum(not o.ok for o in outcomes)
    total = f"{len(outcomes)} programs, {len(outcomes) - failed} ok, {failed} failed"
    if wall_s is not None:
        total += f", wall {wall_s:.2f} s"
    return "\n".join(lines + [total])
