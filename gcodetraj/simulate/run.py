"""One simulation: check that the table belongs to the program and that the loops are stable,
run the drives over it, and measure the result.

Entry call: simulate_table (gcodetraj.api.simulate_program loads the files and calls it).
"""

from __future__ import annotations

import math
import os
import time
from dataclasses import dataclass

import numpy as np

from gcodetraj.errors import ConfigError, GcodetrajError, SourceSpot
from gcodetraj.simulate.integrate import Reference, Response, simulate
from gcodetraj.simulate.model import check_stable, quantisation_bound, spectral_radius
from gcodetraj.simulate.outputs import AXES, following_stats, path_distance, worst_lines

FAR_FACTOR = 2.0  # a setpoint farther than this many tolerances from the program is not its table
FAR_SLACK = 1e-3  # mm


@dataclass
class SimulationRun:
    """The drives' response at every controller tick, the actual table's columns and header, the report."""

    response: Response
    geometry: object  # the Program the contour error is measured against
    setpoint_contour: np.ndarray  # (rows,) the setpoints' own distance to it, mm
    columns: np.ndarray  # (rows, 9): t, x, y, z, ex, ey, ez, contour, line (outputs.COLUMNS)
    meta: dict
    report: dict

    def summary(self) -> str:
        r = self.report
        moving = [ax for ax in AXES if r["following_error"][ax]["max_abs_mm"] > 0] or list(AXES)
        axes = ", ".join(f"{ax} mean {r['following_error'][ax]['mean_abs_mm'] * 1e3:.2f} / max "
                         f"{r['following_error'][ax]['max_abs_mm'] * 1e3:.2f} um" for ax in moving)
        c = r["contour_error"]
        worst = c["worst_lines"][0] if c["worst_lines"] else None
        return (f"{r['source']} <- {r['setpoints']}: following error {axes}; contour error max "
                f"{c['max_mm'] * 1e3:.2f} um (setpoints {c['setpoints_max_mm'] * 1e3:.2f} um)"
                + (f", worst at line {worst['line']} (t {worst['t_s']:.3f} s)" if worst else "")
                + f"; {len(self.response.t)} ticks in {r['wall_time_s']:.2f} s")


def simulate_table(geometry, table, drive, tolerance, program_path: str, table_path: str,
                   machine_path: str | None = None) -> SimulationRun:
    """Simulate ``drive`` (a DriveSection) following ``table`` (a setpoint Table) of ``geometry``
    (the Program the table was checked against); ``tolerance(segment)`` in mm."""
    t0 = time.perf_counter()
    _check_source(table, program_path, table_path)
    ts = drive.sample_period
    stride = _stride(table, ts, table_path)
    drives = drive.axes()
    where = SourceSpot(machine_path or "<defaults>")
    for ax, d in zip(AXES, drives):
        check_stable(d, ts, ax, where)
    planned, allowed = path_distance(geometry, table.p, table.line, tolerance)
    _check_near(table, planned, allowed, program_path, table_path)
    response = simulate(Reference(table.t, table.p, table.v, table.a), drives, ts, drive.interpolation)
    ticks = np.minimum(np.arange(len(table)) * stride, len(response.t) - 1)
    ticks[-1] = len(response.t) - 1
    actual = response.actual[ticks]
    contour, _ = path_distance(geometry, actual, table.line, tolerance)
    columns = np.column_stack([table.t, actual, table.p - actual, contour, table.line])
    meta = {"period_s": float(table.meta["period_s"]), "sample_period_s": float(ts),
            "source": os.path.basename(program_path), "setpoints": os.path.basename(str(table_path)),
            "motion_time_s": float(table.t[-1])}
    report = {
        "format": "gcodetraj-simulate-report-1",
        "source": meta["source"], "setpoints": meta["setpoints"], "mode": table.meta.get("mode", "-"),
        "motion_time_s": meta["motion_time_s"], "sample_period_s": ts, "ticks": len(response.t),
        "interpolation": drive.interpolation,
        "drive": {ax: d.model_dump() for ax, d in zip(AXES, drives)},
        "following_error": following_stats(response.error),
        "contour_error": {"max_mm": float(contour.max()), "mean_mm": float(contour.mean()),
                          "setpoints_max_mm": float(planned.max()),
                          "worst_lines": worst_lines(contour, table.line, table.t, actual)},
        "final_error_mm": response.error[-1].tolist(),
        "saturated_share": dict(zip(AXES, response.saturated.tolist())),
        "largest_pole_abs": {ax: spectral_radius(d, ts)[0] for ax, d in zip(AXES, drives)},
        "quantisation_bound_mm": {ax: quantisation_bound(d, ts) for ax, d in zip(AXES, drives)},
    }
    report["wall_time_s"] = time.perf_counter() - t0
    return SimulationRun(response, geometry, planned, columns, meta, report)


def _header_spot(table_path: str, key: str) -> SourceSpot:
    """Where ``# key:`` sits in a table file (the file alone if it cannot be read or is not a CSV)."""
    try:
        with open(table_path, encoding="utf-8") as f:
            for no, text in enumerate(f, 1):
                if not text.startswith("#"):
                    break
                if text[1:].partition(":")[0].strip() == key:
                    return SourceSpot(table_path, no, 1, text)
    except (OSError, UnicodeDecodeError):
        pass
    return SourceSpot(str(table_path))


def _check_source(table, program_path: str, table_path: str) -> None:
    source, name = str(table.meta.get("source", "")), os.path.basename(program_path)
    if source != name:
        raise GcodetrajError(f"this table was made from {source or 'an unnamed program'} (its '# source:' header), "
                             f"not from {name}: give the program it was compiled from",
                             _header_spot(table_path, "source"))


def _stride(table, ts: float, table_path: str) -> int:
    h = float(table.meta["period_s"])
    stride = round(h / ts)
    if stride < 1 or not math.isclose(stride * ts, h, rel_tol=1e-9):
        raise ConfigError(f"[drive] sample_period = {ts:g} s does not divide the table's period {h:g} s: the "
                          "controller reads the table at whole multiples of its sampling period",
                          _header_spot(table_path, "period_s"))
    return stride


def _check_near(table, planned: np.ndarray, allowed: np.ndarray, program_path: str, table_path: str) -> None:
    far = planned - (FAR_FACTOR * allowed + FAR_SLACK)
    row = int(np.argmax(far))
    if far[row] > 0:
        raise GcodetrajError(
            f"the table does not follow {os.path.basename(program_path)}: row {row} (t = {table.t[row]:.4f} s, "
            f"line {int(table.line[row])}) is {planned[row]:.4g} mm from the programmed path, more than "
            f"{FAR_FACTOR:g} x its tolerance {allowed[row]:g} mm; is it the table of another program or of "
            "another start point (--start)?", SourceSpot(str(table_path)))
