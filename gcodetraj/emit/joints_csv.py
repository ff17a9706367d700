"""Joint setpoint table as CSV (format gcodetraj-joints-1), written atomically.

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

import numpy as np

from gcodetraj.emit.atomic import atomic_write
from gcodetraj.emit.table_csv import _meta_text, format_numbers

FORMAT = "gcodetraj-joints-1"
COLUMNS = ("t", "q1", "q2", "q3", "dq1", "dq2", "dq3", "ddq1", "ddq2", "ddq3", "x", "y", "vx", "vy")
FIRST_KEYS = ("format", "units", "period_s", "catch_time_s", "decel_time_s")
CHUNK_ROWS = 20000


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
    header = [f"# {k}: {_meta_text(fixed[k] if k in fixed else meta[k])}\n" for k in keys]
    row = ",".join(["%s"] * len(COLUMNS)) + "\n"
    with atomic_write(path) as f:
        f.writelines(header)
        f.write(",".join(COLUMNS) + "\n")
        for lo in range(0, len(numeric), CHUNK_ROWS):
            part = numeric[lo:lo + CHUNK_ROWS]
            f.write((row * len(part)) % tuple(format_numbers(part)))
