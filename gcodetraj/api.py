"""The library's face: one entry call a job, each returning a result object.

    from gcodetraj.api import compile_program
    from gcodetraj.config import load_machine
    result = compile_program("part.nc", load_machine("machine.toml"))
    result.table.p, result.report["motion_time_s"]

- ``compile_program`` (+ ``write_outputs``): plan, sample and densely check a program;
- ``verify_program``: check a table against its program and the limits;
- ``pareto_program`` (+ ``write_pareto_outputs``): the time-jerk front along one curve;
- ``catch_program`` (+ ``write_catch_outputs``): the reduced-impact catch of the 3-link arm;
- ``simulate_program`` (+ ``write_simulation_outputs``): how the feed drives follow a table.

Nothing is returned, and nothing is written, unless the dense check passed (simulate_program
reads a table that exists and checks that it belongs to the program and that the loops are
stable: it shows what a table, even one that fails the check, would do on the machine). The CLI
(gcodetraj/cli/) only parses options, calls these and prints.
"""

from __future__ import annotations

import functools
import os
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from functools import partial

from gcodetraj.config import PERIOD_RANGE, MachineConfig
from gcodetraj.errors import ConfigError, GcodetrajError, GcodetrajWarning, SourceSpot, VerificationError
from gcodetraj.geometry.base import Program


@dataclass
class CompileResult:
    program: Program
    trajectory: object  # gcodetraj.trajectory.Trajectory
    table: object  # gcodetraj.emit.sample.Table
    verification: object  # gcodetraj.verify.VerifyResult
    report: dict

    def summary(self) -> str:
        from gcodetraj.verify import format_ratio

        r = self.report
        worst = format_ratio(max(max(r["max_ratio"][q]) for q in ("v", "a", "j")))
        c = r["worst_contour"]
        contour = (f"worst contour error {c['error_mm']:.3g} mm at line {c['line']} ({c['ratio']:.3f} of its "
                   f"{c['tolerance_mm']:g} mm tolerance)" if c else "no contour error")
        fallbacks = len(r["solver"]["fallbacks"])
        return (f"{r['source']}: motion {r['motion_time_s']:.4f} s, wall {r['wall_time_s']:.2f} s, "
                f"worst limit ratio {worst}, {contour}" + (
                    f", {fallbacks} fallback{'s' * (fallbacks != 1)} to the safe plan (see the report)"
                    if fallbacks else ""))


def _block_durations(traj) -> dict[str, float]:
    out: dict[int, float] = {}
    for piece in traj.pieces:
        marks = list(piece.line_marks) + [(1.0, None)]
        for (tau0, line), (tau1, _) in zip(marks, marks[1:]):
            out[line] = out.get(line, 0.0) + (tau1 - tau0) * piece.duration
    return {str(k): round(v, 12) for k, v in sorted(out.items())}


def _report(program, config, plan, ratios, check, wall) -> dict:
    limits = config.limits.to_limits()
    contour = next((c for c in check.checks if c.name == "contour"), None)
    return {
        "format": "gcodetraj-report-1",
        "source": os.path.basename(program.file),
        "motion_time_s": float(plan.trajectory.duration),
        "block_durations_s": _block_durations(plan.trajectory),
        "max_ratio": ratios,
        "max_contour_error_mm": float(contour.detail.get("max_error_mm", 0.0)) if contour else 0.0,
        "max_contour_error_ratio": float(contour.worst_ratio) if contour else 0.0,  # error / that block's tolerance
        # the row of the largest ratio: its error, the block that judged it and that block's tolerance
        "worst_contour": ({"ratio": float(contour.worst_ratio), "error_mm": contour.detail["worst_error_mm"],
                           "tolerance_mm": contour.detail["worst_tolerance_mm"], "line": contour.detail["worst_line"]}
                          if contour and "worst_line" in contour.detail else None),
        "tolerance_mm": config.planner.tolerance,
        "limits": limits.to_json(),
        "period_s": config.planner.period,
        "solver": plan.stats.to_json(),
        "verify": {c.name: {"ok": c.ok, "worst_ratio": c.worst_ratio, "where": c.where} for c in check.checks},
        "notes": list(program.notes),  # what the interpreter read and ignored, or assumed
        "wall_time_s": wall,
    }


def planner(mode: str):
    """The planner of a ``compile --mode``: each answers plan(program, config, progress)."""
    if mode == "coupled":
        from gcodetraj.plan.coupled import plan_coupled

        return plan_coupled
    from gcodetraj.plan.exact import plan_exact

    exact = {"exact": partial(plan_exact, method="hull"),
             "stop": partial(plan_exact, method="hull", stop_every_block=True),
             "grid": partial(plan_exact, method="grid")}
    return exact[mode]


MODES = ("coupled", "exact", "stop", "grid")  # the keys planner() knows


def _plan(path, config, start, progress, mode, workers=1, scheduler=None):
    """Load and plan a program -> (program, PlanResult); ``workers`` > 1 or ``scheduler``
    plans the runs between programmed stops in parallel (coupled mode, plan/split.py)."""
    from gcodetraj.gcode.load import load_program

    if mode not in MODES:
        raise GcodetrajError(f"unknown mode {mode!r}: expected one of {', '.join(MODES)}")
    program = load_program(path, start, config.gcode_options())
    if not program.segments:
        raise GcodetrajError("the program has no motion to plan", SourceSpot(path))
    if mode == "coupled" and (workers > 1 or scheduler):
        from gcodetraj.plan.coupled import plan_coupled
        from gcodetraj.plan.split import dask_runs, pool_runs

        runs = dask_runs(scheduler, progress) if scheduler else pool_runs(workers, progress)
        return program, plan_coupled(program, config, None, runs)
    return program, planner(mode)(program, config, progress)


LONG_ROWS = 4_000_000  # a table this long gets the planner's LP cache back before it is checked and written
TOLERANCE_POLICY = ("G0 rapid_tolerance_mm; G61 exact_tolerance_mm; G64 P its P (at least exact_tolerance_mm); "
                    "else tolerance_mm")


def table_meta(path, config: MachineConfig, duration: float, mode: str, start, machine: str | None) -> dict:
    """The table's header: what it was compiled from, so that it can be checked again alone
    (``verify`` takes the limits, tolerances and start from here when given none)."""
    from gcodetraj import __version__
    from gcodetraj.emit.table_csv import format_numbers

    lim, opts, gcode = config.limits.to_limits(), config.planner, config.gcode
    return {"period_s": float(opts.period), "source": os.path.basename(path), "motion_time_s": float(duration),
            "mode": mode, "tolerance_mm": opts.tolerance, "rapid_tolerance_mm": opts.rapid_tolerance,
            "exact_tolerance_mm": opts.exact_tolerance, "tolerance_policy": TOLERANCE_POLICY,
            "vmax_mm_s": ",".join(format_numbers(lim.vmax)), "amax_mm_s2": ",".join(format_numbers(lim.amax)),
            "jmax_mm_s3": ",".join(format_numbers(lim.jmax)), "start_mm": ",".join(format_numbers(start)),
            "machine_file": machine or "none (defaults and flags)", "block_delete": str(gcode.block_delete).lower(),
            "tool_table": gcode.tool_table or "none", "subroutine_path": os.pathsep.join(gcode.subroutine_path) or "none",
            "gcodetraj_version": __version__}


def recorded_config(meta: dict) -> tuple[MachineConfig | None, tuple | None]:
    """The machine configuration and start point a table's header records (None where absent)."""
    from gcodetraj.config import load_machine

    def triple(key):
        return [float(v) for v in str(meta[key]).split(",")]

    try:
        start = tuple(triple("start_mm")) if "start_mm" in meta else None
        if "vmax_mm_s" not in meta:
            return None, start
        gcode = {}
        if "block_delete" in meta:  # how the program was read
            tools, folders = str(meta.get("tool_table", "none")), str(meta.get("subroutine_path", "none"))
            gcode = {"block_delete": str(meta["block_delete"]) == "true", "tool_table": None if tools == "none" else tools,
                     "subroutine_path": () if folders == "none" else tuple(folders.split(os.pathsep))}
        return load_machine(None, {
            "limits": {"vmax": triple("vmax_mm_s"), "amax": triple("amax_mm_s2"), "jmax": triple("jmax_mm_s3")},
            "planner": {"tolerance": float(meta["tolerance_mm"]), "rapid_tolerance": float(meta["rapid_tolerance_mm"]),
                        "exact_tolerance": float(meta["exact_tolerance_mm"])}, "gcode": gcode}), start
    except (KeyError, ValueError, ConfigError) as e:
        raise GcodetrajError(f"the table's header records unreadable limits: {e}") from None


def _exact_where_unchecked(compile_fn):
    """A coupled plan that fails the dense check is planned again in exact mode, which keeps the
    programmed path itself, and a warning says so. Fuzzing found coupled tables whose order
    check failed where a path doubles back on itself within its tolerance (0.3 mm arcs at 0.2 mm);
    exact mode's table is checked the same way, and if it fails too, that error is raised."""

    @functools.wraps(compile_fn)
    def run(path, config, *args, mode: str = "coupled", **kwargs):
        try:
            return compile_fn(path, config, *args, mode=mode, **kwargs)
        except VerificationError as e:
            if mode != "coupled":
                raise
            failed = "; ".join(line.strip() for line in e.message.splitlines()[1:])
            warnings.warn(GcodetrajWarning(f"the coupled plan failed the dense check ({failed}): planned in exact "
                                           "mode instead, along the programmed path", SourceSpot(path)), stacklevel=2)
            return compile_fn(path, config, *args, mode="exact", **kwargs)

    return run


@_exact_where_unchecked
def compile_program(path: str, config: MachineConfig, start=(0.0, 0.0, 0.0),
                    progress: Callable[[int, int], None] | None = None, mode: str = "coupled") -> CompileResult:
    """Load, plan, sample and densely check a program, the table in memory (for programs that
    fit; ``compile_to`` streams any length to a file). Raises GcodetrajError on any failure.

    ``mode``: "coupled" (reshape within the tolerance, the default), "exact" (time-optimal along
    the unchanged path), "stop" (exact mode with a stop at the end of every block, the
    exact-stop baseline) or "grid" (the thesis's grid-only baseline, for comparison; its tables
    usually fail the dense check). ``config.planner.exact_spans`` sets N for exact/stop/grid.
    ``progress(done_pieces, total_pieces)`` goes to the planner."""
    from gcodetraj.emit.sample import sample
    from gcodetraj.verify import verify_table

    t0 = time.perf_counter()
    program, plan = _plan(path, config, start, progress, mode)
    table = sample(plan.trajectory, config.planner.period, os.path.basename(path))
    table.meta.update(table_meta(path, config, plan.trajectory.duration, mode, start, None))
    limits = config.limits.to_limits()
    check = verify_table(table, program, limits, config.planner.tolerance_for)
    _require_pass(check, "the planned table", path)
    report = _report(program, config, plan, limits.ratios(table.v, table.a, table.j), check,
                     time.perf_counter() - t0)
    report["mode"] = mode
    return CompileResult(program, plan.trajectory, table, check, report)


def write_outputs(result: CompileResult, output: str, fmt: str, report_path: str | None) -> None:
    from gcodetraj.emit.report import write_report
    from gcodetraj.emit.table_csv import write_csv
    from gcodetraj.emit.table_npz import write_npz

    if fmt == "npz":
        if output == "-":
            raise GcodetrajError("npz output cannot go to stdout; give -o FILE.npz")
        write_npz(result.table, output)
    else:
        write_csv(result.table, output)
    if report_path:
        write_report(result.report, report_path)


# --- compile of any length: streamed to the output -------------------------------------------

@_exact_where_unchecked
def compile_to(path: str, config: MachineConfig, output: str, fmt: str = "csv", *, columns=("x", "y", "z"),
               report_path: str | None = None, start=(0.0, 0.0, 0.0), progress=None, mode: str = "coupled",
               workers: int = 1, scheduler: str | None = None, dry_run: bool = False,
               machine: str | None = None) -> CompileResult:
    """Plan a program and stream its table to ``output`` in chunks (sample, dense check, write),
    so memory does not grow with its length; the result holds no table.

    The outputs are checked before planning (a missing folder, a directory, npz to a stream),
    the free space before writing. A file gets the table only if the whole check passed (a
    temporary file renamed at the end); a stream (``-``, a FIFO, a device) is checked in a
    first pass and written in a second. ``dry_run``: plan, then report motion time, rows and
    each format's size (``report["sizes"]``) without writing anything."""
    from gcodetraj.emit.atomic import check_writable, resolve
    from gcodetraj.emit.report import write_report
    from gcodetraj.emit.sample import table_rows
    from gcodetraj.emit.stream import (
        check_free_space,
        stream_table,
        table_sizes,
        table_writer,
    )
    from gcodetraj.verify import DenseCheck

    t0 = time.perf_counter()
    if not dry_run:
        folder = check_writable(output, "npz output is a zip archive" if fmt == "npz" else None)
        if report_path:
            check_writable(report_path)
    program, plan = _plan(path, config, start, progress, mode, workers, scheduler)
    traj, period = plan.trajectory, config.planner.period
    meta = table_meta(path, config, traj.duration, mode, start, machine)
    rows, _ = table_rows(traj.duration, period)
    if mode == "coupled" and rows > LONG_ROWS:
        from gcodetraj.plan.window import release_lps

        release_lps()
    sizes = table_sizes(traj, period, meta, columns)
    limits = config.limits.to_limits()
    check = DenseCheck(program, limits, config.planner.tolerance_for, period)
    if dry_run:
        report = {"source": meta["source"], "motion_time_s": traj.duration, "rows": rows, "sizes": sizes,
                  "period_s": period, "solver": plan.stats.to_json()}
        return CompileResult(program, traj, None, None, report)
    if folder:
        check_free_space(output, folder, sizes[fmt] * (2 if fmt == "npz" else 1), rows)  # npz: columns, then the zip
    if resolve(output)[1]:  # a stream cannot be taken back: check everything first
        peaks = stream_table(traj, period, check)
        verdict = check.result()
        _require_pass(verdict, "the planned table", path)
        with table_writer(output, fmt, meta, columns) as write:
            stream_table(traj, period, write=write)
    else:
        with table_writer(output, fmt, meta, columns) as write:
            peaks = stream_table(traj, period, check, write)
            verdict = check.result()
            _require_pass(verdict, "the planned table", path)
    ratios = {q: (peaks[k] / lim).tolist() for k, (q, lim) in enumerate(zip("vaj", limits))}
    report = _report(program, config, plan, ratios, verdict, time.perf_counter() - t0)
    report.update({"mode": mode, "rows": rows})
    if mode == "coupled" and plan.stats.runs == 1:
        report["split"] = ("no programmed stops (M0, M1, M2, M6, G4, G61.1, G61 corners): "
                           "planned in one run, serially")
    elif mode != "coupled":
        report["split"] = f"--mode {mode} plans its chains serially"
    if report_path:
        write_report(report, report_path)
    return CompileResult(program, traj, None, verdict, report)


def dry_run_summary(result: CompileResult) -> str:
    """``--dry-run``: motion time, rows and each format's size."""
    from gcodetraj.emit.stream import size_text

    r = result.report
    sizes = ", ".join(f"{fmt} {'about ' if fmt != 'npz' else ''}{size_text(n)}" for fmt, n in r["sizes"].items())
    return (f"{r['source']}: motion {r['motion_time_s']:.4f} s, {r['rows']:,} rows at {r['period_s']:g} s; "
            f"{sizes}; nothing written (--dry-run)")


def verify_program(program_path: str, table_path: str, config: MachineConfig | None = None, start=None,
                   gcode_options=None):
    """Check a table file (CSV or NPZ) against its program and the limits -> VerifyResult.
    ``config``, ``start`` or ``gcode_options`` (how the program is read: block delete, tool
    table, subroutine path) None: the ones the table's header records (else the defaults)."""
    from gcodetraj.config import load_machine
    from gcodetraj.emit.read import table_chunks
    from gcodetraj.gcode.load import load_program
    from gcodetraj.verify import verify_chunks

    meta, chunks = table_chunks(table_path, program_path)
    recorded, recorded_start = recorded_config(meta)
    recorded = recorded or load_machine(None)
    config = config or recorded
    start = start if start is not None else recorded_start or (0.0, 0.0, 0.0)
    program = load_program(program_path, start, gcode_options or recorded.gcode_options())
    return verify_chunks(meta, chunks, _checked_path(program, program_path, meta), config.limits.to_limits(),
                         config.planner.tolerance_for)


def _require_pass(check, what: str, path: str) -> None:
    if not check.ok:
        bad = [c for c in check.checks if not c.ok]
        raise VerificationError(f"{what} failed the dense check, nothing was written:\n"
                                + "\n".join(f"  {c.name}: {c.where} {c.detail}" for c in bad), SourceSpot(path))


@dataclass
class ParetoRun:
    """The front along one curve, the chosen point's checked table, and its report."""

    result: object  # gcodetraj.plan.pareto.ParetoResult
    table: object  # gcodetraj.emit.sample.Table
    verification: object  # gcodetraj.verify.VerifyResult
    report: dict
    fit: dict | None  # the G1 chain's fit (method, via_points, n_ctrl, max_deviation_mm), None for a NURBS

    def summary(self) -> str:
        r, name, chosen = self.result, self.report["source"], self.result.chosen
        head = ""
        if self.fit:
            f = self.fit
            head = (f"{name}: {f['method']} fit of {f['via_points']} via-points, {f['n_ctrl']} control points; "
                    f"max deviation from the G1 polyline {f['max_deviation_mm']:.4g} mm\n")
        return head + (f"{name}: {'linear u = lambda t, ' if r.stats['reparam'] == 'linear' else ''}"
                       f"front of {len(r.points)} points, t_f {r.points[0].t_f:.4f}..{r.points[-1].t_f:.4f} s; "
                       f"{'knee' if chosen is r.knee else 'chosen'} omega {chosen.omega:.4f}: t_f {chosen.t_f:.4f} s, "
                       f"J {chosen.jerk_integral:.6g} mm^2/s^5; {r.stats['nlp_solves']} NLP solves, "
                       f"{r.stats['wall_time_s']:.1f} s")


PARETO_PATHS = ("moves", "fit")  # what a G1 chain's table follows, and is checked against


def pareto_program(path: str, config: MachineConfig, start=(0.0, 0.0, 0.0), *, fit: str = "interpolate",
                   fit_points: int | None = None, reparam: str = "bspline", t_max: float | None = None,
                   omega: float | None = None, n_ctrl: int = 16, p_limit: float = 0.01,
                   follow: str = "moves", progress: Callable[[int, int], None] | None = None) -> ParetoRun:
    """The time-jerk Pareto front along one smooth curve (a G5.2 block, or a fitted G1 chain),
    and the knee (or ``omega``'s point) as a densely checked table.

    ``follow`` (G1 chains): "moves", the programmed moves are the path, so the fitted curve must
    stay within their tolerance (refused before planning otherwise); "fit", the via-points are
    the design intent, the table follows the fitted curve, records so, and is checked against it
    (as ``verify_program`` does for such a table)."""
    from gcodetraj.emit.sample import sample
    from gcodetraj.gcode.load import load_program
    from gcodetraj.plan.pareto import plan_pareto
    from gcodetraj.plan.pareto_path import pareto_curve, require_within_tolerance
    from gcodetraj.verify import verify_table

    if follow not in PARETO_PATHS:
        raise GcodetrajError(f"unknown path {follow!r}: expected one of {', '.join(PARETO_PATHS)}")
    program = load_program(path, start, config.gcode_options())
    curve = pareto_curve(program, path, fit, fit_points, end_rest=reparam == "linear")
    if curve.fit and follow == "moves":
        require_within_tolerance(curve, program, path, config.planner.tolerance_for)
    limits = config.limits.to_limits()
    result = plan_pareto(curve.seg, limits, t_max, omega, n_ctrl, p_limit, reparam, progress)
    table = sample(result.trajectory(curve.u_marks), config.planner.period, os.path.basename(path))
    checked_against = curve.program if curve.fit and follow == "fit" else program
    check = verify_table(table, checked_against, limits, config.planner.tolerance_for)
    _require_pass(check, "the chosen point's table", path)
    chosen = result.chosen
    table.meta.update({"mode": "pareto" if reparam == "bspline" else "pareto-linear", "omega": chosen.omega,
                       "knee": chosen is result.knee, "tolerance_mm": config.planner.tolerance})
    if curve.fit:
        table.meta.update({"path": follow, "fit": fit, "fit_points": len(curve.fit["control_points"]),
                           "fit_end_rest": curve.fit["end_rest"],
                           "fit_deviation_mm": curve.fit["max_deviation_mm"]})
    return ParetoRun(result, table, check, _pareto_report(path, config, result, table, check, curve.fit), curve.fit)


def _checked_path(program: Program, program_path: str, meta: dict) -> Program:
    """What a table is checked against: the program, or for a pareto table that follows its
    fitted curve (``path: fit`` in its header) that same curve, fitted again from the program."""
    if meta.get("path") != "fit":
        return program
    from gcodetraj.plan.pareto_path import pareto_curve

    try:
        n_fit = int(meta["fit_points"]) if meta.get("fit") == "approximate" else None
        end_rest = str(meta.get("fit_end_rest")) == "True"
        return pareto_curve(program, program_path, str(meta["fit"]), n_fit, end_rest).program
    except (KeyError, ValueError):
        raise GcodetrajError("the table says it follows a fitted curve (path: fit) but its header lacks "
                             "fit, fit_points or fit_end_rest", SourceSpot(program_path)) from None


def _pareto_report(path, config, result, table, check, fit) -> dict:
    limits = config.limits.to_limits()
    st = result.stats
    return {
        "format": "gcodetraj-pareto-report-1",
        "source": os.path.basename(path),
        "reparam": st["reparam"],
        "segment": {"kind": result.seg.kind, "line": result.seg.line, "length_mm": result.seg.length},
        "fit": fit,
        "path_derivative_bounds": result.bounds.tolist(),
        "limits": {**limits.to_json(), "feed_mm_s": float(result.seg.feed)},
        "t_max_s": result.t_max,
        "utopia": list(st["utopia"]), "nadir": list(st["nadir"]),
        "knee": result.knee.to_json(result.normalised(result.knee)),
        "chosen": result.chosen.to_json(result.normalised(result.chosen)),
        "points": [q.to_json(result.normalised(q)) for q in result.points],
        "solver": {k: st[k] for k in ("nlp_solves", "resolves", "failed", "dropped_dominated", "n_ctrl", "degree",
                                      "p_limit", "n_spans") if k in st},
        **({"lambda": st["lambda"]} if "lambda" in st else {"chosen_span_bounds": st["chosen_span_bounds"]}),
        "motion_time_s": float(table.t[-1]),
        "max_ratio": limits.ratios(table.v, table.a, table.j),
        "verify": {c.name: {"ok": c.ok, "worst_ratio": c.worst_ratio, "where": c.where} for c in check.checks},
        "period_s": config.planner.period,
    }


def write_pareto_outputs(run: ParetoRun, output: str, front_path: str, report_path: str | None,
                         figures: dict | None = None, plot_dir: str | None = None) -> None:
    """The front CSV (omega,t_f,jerk_integral), the table, the report and any figures."""
    from gcodetraj.emit.atomic import atomic_write
    from gcodetraj.emit.report import write_report
    from gcodetraj.emit.table_csv import write_csv

    with atomic_write(front_path) as f:
        f.write("omega,t_f,jerk_integral\n")
        for q in run.result.points:
            f.write(f"{q.omega!r},{q.t_f!r},{q.jerk_integral!r}\n")
    write_csv(run.table, output)
    if report_path:
        write_report(run.report, report_path)
    if figures:
        from gcodetraj.plot.save import save_figures

        save_figures(figures, plot_dir, os.path.splitext(run.report["source"])[0], "png")


@dataclass
class CatchRun:
    """A planned, densely checked catch: row times, the joint table's columns, its header and report."""

    result: object  # gcodetraj.catch.plan.CatchResult
    t: object  # (n,) row times
    columns: object  # (n, 13) in the gcodetraj-joints-1 order
    meta: dict
    report: dict

    def summary(self) -> str:
        return self.result.summary()


def catch_program(spec_path: str, period: float = 0.001) -> CatchRun:
    """Plan the reduced-impact catch a spec (TOML) describes and check its sampled table."""
    import math

    from gcodetraj.catch.plan import plan_catch
    from gcodetraj.catch.spec import load_catch_spec

    lo, hi = PERIOD_RANGE
    if not (math.isfinite(period) and lo <= period <= hi):
        raise ConfigError(f"period = {period:g} s is out of range: expected {lo:g} <= period <= {hi:g} s")
    result = plan_catch(load_catch_spec(spec_path))
    t, cols = result.sample(period)
    result.verify(cols)  # nothing is written unless the dense check passes
    meta = {"period_s": float(period), "catch_time_s": result.t_c, "decel_time_s": result.t_d,
            "source": os.path.basename(spec_path)}
    report = result.report(cols)
    report["period_s"] = float(period)
    return CatchRun(result, t, cols, meta, report)


def write_catch_outputs(run: CatchRun, output: str, report_path: str | None) -> None:
    from gcodetraj.catch.table import write_joints_csv
    from gcodetraj.emit.report import write_report

    write_joints_csv(run.t, run.columns, run.meta, output)
    if report_path:
        write_report(run.report, report_path)


def simulate_program(program_path: str, table, config: MachineConfig, start=(0.0, 0.0, 0.0), *,
                     tolerance: float | None = None, machine_path: str | None = None, table_path: str | None = None):
    """How the feed drives of ``config.drive`` follow a setpoint table of a program ->
    simulate.run.SimulationRun (the response at every controller tick, the actual table, the report).

    ``table``: a table file (CSV or NPZ) or a Table (e.g. CompileResult.table, or one sampled from
    a planner whose tables fail the dense check, such as planner("grid")); ``table_path`` names
    it then. A `gcodetraj pareto --path fit` table follows the curve fitted to a G1 chain, as its
    header records: the contour error is measured against that curve, fitted again as pareto did.
    ``tolerance`` (mm): the default tolerance the table was planned with (else its tolerance_mm
    header, else the machine's); rows more than twice their tolerance from the program are refused.
    Raises GcodetrajError if the table is not the program's, or a loop is unstable."""
    from gcodetraj.emit.read import read_table
    from gcodetraj.gcode.load import load_program
    from gcodetraj.simulate.run import simulate_table

    if isinstance(table, (str, os.PathLike)):
        table_path = os.fspath(table)
        table = read_table(table_path)
    program = load_program(program_path, start, config.gcode_options())
    if not program.segments:
        raise GcodetrajError("the program has no motion to simulate", SourceSpot(program_path))
    geometry = _checked_path(program, program_path, table.meta)
    tol = tolerance if tolerance is not None else table.meta.get("tolerance_mm")
    planner_options = config.planner if tol is None else config.planner.model_copy(update={"tolerance": float(tol)})
    return simulate_table(geometry, table, config.drive, planner_options.tolerance_for, program_path,
                          table_path or "<table>", machine_path)


def write_simulation_outputs(run, output: str, report_path: str | None, plot_dir: str | None = None,
                             fmt: str = "png") -> list[str]:
    """The actual table, the report and (with ``plot_dir``) the figures; returns the figure files."""
    from gcodetraj.emit.report import write_report
    from gcodetraj.simulate.outputs import write_actual_csv

    figures = []
    if plot_dir:  # drawn first: a missing matplotlib fails before anything is written
        from gcodetraj.simulate.plot import simulation_figures

        figures = simulation_figures(run, plot_dir, fmt)
    write_actual_csv(run.columns, run.meta, output)
    if report_path:
        write_report(run.report, report_path)
    return figures
