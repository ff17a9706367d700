"""What a simulation gives the user: the actual-positions table, the contour error and the report.

The actual table (CSV, in the setpoint contract's style):

    # format: gcodetraj-actual-1
    # units: mm
    # period_s: 0.001            (the setpoint table's rows)
    # sample_period_s: 0.0002    (the controller's, at which the drives were simulated)
    # source: part.nc
    # setpoints: part.csv
    # motion_time_s: ...
    t,x,y,z,ex,ey,ez,contour,line

one row per setpoint row: the tool position, the following error setpoint - tool per axis,
and the contour error (distance of the tool to the programmed geometry, Segment.distance over
the segments of the row's line and its neighbours, as verify and plot measure it). The last
row is the first controller tick at or after the table's end.
"""

from __future__ import annotations

import numpy as np

from gcodetraj.emit.atomic import atomic_write
from gcodetraj.emit.sample import Table
from gcodetraj.emit.table_csv import format_numbers
from gcodetraj.plot.deviation import deviations

FORMAT = "gcodetraj-actual-1"
COLUMNS = ("t", "x", "y", "z", "ex", "ey", "ez", "contour", "line")
AXES = ("x", "y", "z")
WORST_LINES = 5


def path_distance(geometry, points: np.ndarray, lines: np.ndarray, tolerance) -> tuple[np.ndarray, np.ndarray]:
    """Distance (mm) of each point to the programmed geometry near its source line, and the
    tolerance of the nearest segment."""
    zero = np.zeros_like(points)
    return deviations(geometry, Table(np.zeros(len(points)), points, zero, zero, zero, lines), tolerance)


def following_stats(error: np.ndarray) -> dict:
    """Per axis: mean, standard deviation and maximum of |following error| (mm), as the thesis reports them."""
    a = np.abs(error)
    return {ax: {"mean_abs_mm": float(a[:, k].mean()), "std_abs_mm": float(a[:, k].std()),
                 "max_abs_mm": float(a[:, k].max())} for k, ax in enumerate(AXES)}


def worst_lines(contour: np.ndarray, lines: np.ndarray, t: np.ndarray, points: np.ndarray, count: int = WORST_LINES):
    """The ``count`` source lines of largest contour error, each with where its worst row is."""
    out = []
    for row in np.argsort(-contour, kind="stable"):
        if len(out) == count:
            break
        if all(int(lines[row]) != o["line"] for o in out):
            out.append({"line": int(lines[row]), "contour_error_mm": float(contour[row]), "t_s": float(t[row]),
                        "position_mm": points[row].tolist()})
    return out


def write_actual_csv(columns: np.ndarray, meta: dict, path) -> None:
    """``columns``: (n, 9) in COLUMNS order; ``meta``: header keys after format and units."""
    row = ",".join(["%s"] * len(COLUMNS)) + "\n"
    with atomic_write(path) as f:
        f.write(f"# format: {FORMAT}\n# units: mm\n")
        for key, value in meta.items():
            f.write(f"# {key}: {format_numbers([value])[0] if isinstance(value, float) else value}\n")
        f.write(",".join(COLUMNS) + "\n")
        for lo in range(0, len(columns), 20000):
            part = columns[lo:lo + 20000]
            f.write((row * len(part)) % tuple(format_numbers(part)))
