"""Setpoints as input for LinuxCNC's ``halstreamer``: one line per servo period, no header.

Each line holds the chosen columns (``x,y,z`` by default; velocities ``vx,vy,vz`` too),
separated by one space, ending in ``\\n``; numbers in the same lossless, locale-free form as
the CSV (shortest round-trip text, which strtod(3) reads back to the same double). Lines
starting with ``#`` are comments to halstreamer, so none are written: the file is data only.
Written atomically through emit/atomic.py; equal tables give equal bytes.
"""

from __future__ import annotations

import numpy as np

from gcodetraj.emit.atomic import atomic_write
from gcodetraj.emit.sample import Table
from gcodetraj.emit.table_csv import CHUNK_ROWS, format_numbers

COLUMNS = {"x": ("p", 0), "y": ("p", 1), "z": ("p", 2), "vx": ("v", 0), "vy": ("v", 1), "vz": ("v", 2)}
DEFAULT_COLUMNS = ("x", "y", "z")


def parse_columns(text: str) -> tuple[str, ...]:
    """``"x,y,z"`` -> ("x", "y", "z"); ValueError names an unknown or repeated column."""
    names = tuple(c.strip().lower() for c in text.split(","))
    unknown = [c for c in names if c not in COLUMNS]
    if unknown or not names:
        raise ValueError(f"unknown column(s) {', '.join(map(repr, unknown))}; choose from {','.join(COLUMNS)}")
    if len(set(names)) != len(names):
        raise ValueError(f"a column is given twice in {text!r}")
    return names


def write_halstreamer(table: Table, path, columns=DEFAULT_COLUMNS) -> None:
    """Write ``table``'s ``columns`` to ``path`` atomically (``-``: standard output)."""
    with atomic_write(path) as f:
        write_halstreamer_rows(f, columns, table.p, table.v)


def write_halstreamer_rows(f, columns, p, v) -> None:
    """Rows of the chosen columns, in order; called once per chunk."""
    cols = {"p": p, "v": v}
    data = np.column_stack([cols[COLUMNS[c][0]][:, COLUMNS[c][1]] for c in columns])
    row = " ".join(["%s"] * len(columns)) + "\n"
    for lo in range(0, len(data), CHUNK_ROWS):
        part = data[lo:lo + CHUNK_ROWS]
        f.write((row * len(part)) % tuple(format_numbers(part)))
