"""Joint setpoint table as CSV (format gcodetraj-joints-1), written atomically; read_joints_csv reads it back.

    # format: gcodetraj-joints-1
    # units: rad, m
    # period_s: 0.001
    # catch_time_s: 0.3
    # decel_time_s: 0.67
    # <other meta keys, sorted>: <value>
    t,q1,q2,q3,dq1,dq2,dq3,ddq1,ddq2,ddq3,x,y,vx,vy

Numbers as in the setpoint contract (table_csv.format_numbers): lossless and byte-stable.
"""

from __future__ import annotations

import io
from dataclasses import dataclass, field

import numpy as np

from gcodetraj.emit.atomic import atomic_write
from gcodetraj.emit.sample import TableFormatError
from gcodetraj.emit.table_csv import format_numbers, meta_text, raise_bad_row, read_comment_header, read_lines
from gcodetraj.errors import SourceSpot

FORMAT = "gcodetraj-joints-1"
COLUMNS = ("t", "q1", "q2", "q3", "dq1", "dq2", "dq3", "ddq1", "ddq2", "ddq3", "x", "y", "vx", "vy")
FIRST_KEYS = ("format", "units", "period_s", "catch_time_s", "decel_time_s")
NUMERIC_KEYS = ("period_s", "catch_time_s", "decel_time_s")
CHUNK_ROWS = 20000


@dataclass(frozen=True)
class JointsTable:
    """A read joint table: t (n,); q, dq, ddq (n, 3) rad, rad/s, rad/s^2; p, v (n, 2) m, m/s."""

    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    ddq: np.ndarray
    p: np.ndarray
    v: np.ndarray
    meta: dict = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.t)


def is_joints_csv(path) -> bool:
    """Whether the file's first line says it is a gcodetraj-joints-1 table (False if unreadable)."""
    try:
        with open(path, encoding="utf-8", newline="") as f:
            first = f.readline(200)
    except (OSError, UnicodeDecodeError):
        return False
    key, sep, value = first.lstrip("#").partition(":")
    return first.startswith("#") and bool(sep) and key.strip() == "format" and value.strip() == FORMAT


def read_joints_csv(path) -> JointsTable:
    """Read a gcodetraj-joints-1 table; any defect is a TableFormatError naming the file and row."""
    name = str(path)
    lines = read_lines(path)
    meta, row = read_comment_header(lines, name, FORMAT)
    for key in NUMERIC_KEYS:
        try:
            meta[key] = float(meta[key])
        except (KeyError, ValueError):
            raise TableFormatError(f"the header needs a number for '{key}'", SourceSpot(name, 1)) from None
    if row >= len(lines) or lines[row].strip() != ",".join(COLUMNS):
        raise TableFormatError(f"expected the column row '{','.join(COLUMNS)}'",
                               SourceSpot(name, row + 1, 1, lines[row] if row < len(lines) else ""))
    body = lines[row + 1:]
    if not body:
        raise TableFormatError("the table has no rows", SourceSpot(name, row + 1))
    try:
        data = np.loadtxt(io.StringIO("\n".join(body)), delimiter=",", ndmin=2)
    except ValueError:
        data = None
    if data is None or data.shape[1] != len(COLUMNS) or not np.all(np.isfinite(data)):
        raise_bad_row(body, row + 1, name, COLUMNS, last_is_line=False)
    del meta["format"]
    return JointsTable(data[:, 0], data[:, 1:4], data[:, 4:7], data[:, 7:10], data[:, 10:12], data[:, 12:14], meta)




def write_joints_csv(t, columns, meta: dict, path) -> None:
    """Rows t (n,) and columns (n, 13) in COLUMNS order after t; meta needs period, catch and decel times."""
    numeric = np.column_stack([np.asarray(t, dtype=float), np.asarray(columns, dtype=float)])
    if numeric.shape[1] != len(COLUMNS):
        raise ValueError(f"expected {len(COLUMNS)} columns, got {numeric.shape[1]}")
    missing = [k for k in FIRST_KEYS[2:] if k not in meta]
    if missing:
        raise ValueError(f"table meta lacks {missing}")
    fixed = {"format": FORMAT, "units": "rad, m"}
    keys = list(FIRST_KEYS) + sorted(k for k in meta if k not in FIRST_KEYS)
    header = [f"# {k}: {meta_text(fixed[k] if k in fixed else meta[k])}\n" for k in keys]
    row = ",".join(["%s"] * len(COLUMNS)) + "\n"
    with atomic_write(path) as f:
        f.writelines(header)
        f.write(",".join(COLUMNS) + "\n")
        for lo in range(0, len(numeric), CHUNK_ROWS):
            part = numeric[lo:lo + CHUNK_ROWS]
            f.write((row * len(part)) % tuple(format_numbers(part)))
