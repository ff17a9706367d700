"""The library entry points: compile a program to a checked trajectory, and verify a table.

    from gcodetraj.api import compile_program
    from gcodetraj.config import load_machine
    result = compile_program("part.nc", load_machine("machine.toml"))
    result.table.p, result.report["motion_time_s"]

Nothing is returned, and nothing is written, unless the dense check passed.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable
from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np

from gcodetraj.config import MachineConfig
from gcodetraj.errors import GcodetrajError, SourceSpot, VerificationError
from gcodetraj.geometry.base import Program


@dataclass
class CompileResult:
    program: Program
    trajectory: object  # gcodetraj.trajectory.Trajectory
    table: object  # gcodetraj.emit.sample.Table
    verification: object  # gcodetraj.verify.VerifyResult
    report: dict

    def summary(self) -> str:
        r = self.report
        worst = max(max(r["max_ratio"][q]) for q in ("v", "a", "j"))
        return (f"{r['source']}: motion {r['motion_time_s']:.4f} s, wall {r['wall_time_s']:.2f} s, "
                f"worst limit ratio {worst:.3f}, contour error {r['max_contour_error_mm']:.3g} mm "
                f"({r['max_contour_error_ratio']:.3f} of its tolerance), fallbacks {len(r['solver']['fallbacks'])}")


def verification_limits(config: MachineConfig) -> SimpleNamespace:
    v, a, j = config.limits.arrays()
    return SimpleNamespace(vmax=v, amax=a, jmax=j)


def _block_durations(traj) -> dict[str, float]:
    out: dict[int, float] = {}
    for piece in traj.pieces:
        marks = list(piece.line_marks) + [(1.0, None)]
        for (tau0, line), (tau1, _) in zip(marks, marks[1:]):
            out[line] = out.get(line, 0.0) + (tau1 - tau0) * piece.duration
    return {str(k): round(v, 12) for k, v in sorted(out.items())}


def _report(program, config, plan, table, check, wall) -> dict:
    limits = verification_limits(config)
    ratio = {
        "v": (np.max(np.abs(table.v), axis=0) / limits.vmax).tolist(),
        "a": (np.max(np.abs(table.a), axis=0) / limits.amax).tolist(),
        "j": (np.max(np.abs(table.j), axis=0) / limits.jmax).tolist(),
    }
    contour = next((c for c in check.checks if c.name == "contour"), None)
    return {
        "format": "gcodetraj-report-1",
        "source": os.path.basename(program.file),
        "motion_time_s": float(plan.trajectory.duration),
        "block_durations_s": _block_durations(plan.trajectory),
        "max_ratio": ratio,
        "max_contour_error_mm": float(contour.detail.get("max_error_mm", 0.0)) if contour else 0.0,
        "max_contour_error_ratio": float(contour.worst_ratio) if contour else 0.0,  # error / that block's tolerance
        "tolerance_mm": config.planner.tolerance,
        "limits": {"vmax": list(config.limits.vmax), "amax": list(config.limits.amax),
                   "jmax": list(config.limits.jmax)},
        "period_s": config.planner.period,
        "solver": {"pieces": plan.stats.pieces, "windows": plan.stats.windows,
                   "lp_solves": plan.stats.lp_solves, "fallbacks": plan.stats.fallbacks},
        "verify": {c.name: {"ok": c.ok, "worst_ratio": c.worst_ratio, "where": c.where} for c in check.checks},
        "notes": list(program.notes),  # what the interpreter read and ignored, or assumed
        "wall_time_s": wall,
    }


def _check_table_size(traj, planner, path: str) -> None:
    rows = math.ceil(traj.duration / planner.period) + 1
    if rows <= planner.max_rows:
        return
    line, seconds = max(_block_durations(traj).items(), key=lambda kv: kv[1])
    raise GcodetrajError(
        f"the table would have {rows:,} rows ({traj.duration:,.1f} s of motion at a {planner.period:g} s "
        f"period), more than [planner] max_rows = {planner.max_rows:,}; line {line} alone takes "
        f"{seconds:,.1f} s. Raise max_rows in the machine file if this machine has the memory "
        "(about 0.45 kB a row), lengthen the period, or split the program",
        SourceSpot(path, int(line)))


MODES = ("coupled", "exact", "stop", "grid")


def _plan(program, config, mode: str, progress):
    if mode == "coupled":
        from gcodetraj.plan.coupled import plan_coupled

        return plan_coupled(program, config, progress)
    from gcodetraj.plan.exact import plan_exact

    return plan_exact(program, config, method="grid" if mode == "grid" else "hull", stop_every_block=mode == "stop")


def compile_program(path: str, config: MachineConfig, start=(0.0, 0.0, 0.0),
                    progress: Callable[[int, int], None] | None = None, mode: str = "coupled") -> CompileResult:
    """Load, plan, sample and densely check a program. Raises GcodetrajError on any failure.

    ``mode``: "coupled" (reshape within the tolerance, the default), "exact" (time-optimal along
    the unchanged path), "stop" (exact mode with a stop at the end of every block, the
    exact-stop baseline) or "grid" (the thesis's grid-only baseline, for comparison; its tables
    usually fail the dense check). ``config.planner.exact_spans`` sets N for exact/stop/grid.
    ``progress(done_pieces, total_pieces)`` goes to the planner."""
    from gcodetraj.emit.sample import sample
    from gcodetraj.gcode.load import load_program
    from gcodetraj.plan.pieces import tolerance_of
    from gcodetraj.verify import verify_table

    if mode not in MODES:
        raise GcodetrajError(f"unknown mode {mode!r}: expected one of {', '.join(MODES)}")
    t0 = time.perf_counter()
    program = load_program(path, start, config.gcode_options())
    if not program.segments:
        raise GcodetrajError("the program has no motion to plan", SourceSpot(path))
    plan = _plan(program, config, mode, progress)
    _check_table_size(plan.trajectory, config.planner, path)
    table = sample(plan.trajectory, config.planner.period, os.path.basename(path))
    check = verify_table(table, program, verification_limits(config), tolerance_of(config.planner))
    if not check.ok:
        bad = [c for c in check.checks if not c.ok]
        raise VerificationError("the planned table failed the dense check, nothing was written:\n"
                                + "\n".join(f"  {c.name}: {c.where} {c.detail}" for c in bad), SourceSpot(path))
    wall = time.perf_counter() - t0
    report = _report(program, config, plan, table, check, wall)
    report["mode"] = mode
    table.meta.update({"mode": mode, "tolerance_mm": config.planner.tolerance})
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


def verify_file(program_path: str, table_path: str, config: MachineConfig, start=(0.0, 0.0, 0.0)):
    from gcodetraj.emit.table_csv import read_csv
    from gcodetraj.emit.table_npz import read_npz
    from gcodetraj.gcode.load import load_program
    from gcodetraj.plan.pieces import tolerance_of
    from gcodetraj.verify import verify_table

    program = load_program(program_path, start, config.gcode_options())
    table = read_npz(table_path) if table_path.endswith(".npz") else read_csv(table_path)
    return verify_table(table, program, verification_limits(config), tolerance_of(config.planner))
