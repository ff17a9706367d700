"""A setpoint table file (CSV or NPZ, by its name) read back for `verify` and `plot`."""

from __future__ import annotations

import os
import warnings

from gcodetraj.emit.sample import CHUNK_ROWS, Table
from gcodetraj.errors import GcodetrajWarning, SourceSpot


def read_table(table_path: str, program_path: str | None = None) -> Table:
    """The table; with ``program_path``, a warning when the table says it was made from another
    program (its ``source:``), since it is then checked or drawn against the wrong geometry."""
    from gcodetraj.emit.table_csv import read_csv
    from gcodetraj.emit.table_npz import read_npz

    table = read_npz(table_path) if table_path.endswith(".npz") else read_csv(table_path)
    _warn_other_source(table.meta, table_path, program_path)
    return table


def table_chunks(table_path: str, program_path: str, rows: int = CHUNK_ROWS):
    """(header, iterator of (t, p, v, a, j, line) ``rows`` at a time): a table of any length
    read in bounded memory, with read_table's warning."""
    from gcodetraj.emit.table_csv import csv_chunks
    from gcodetraj.emit.table_npz import npz_chunks

    meta, chunks = (npz_chunks if table_path.endswith(".npz") else csv_chunks)(table_path, rows)
    _warn_other_source(meta, table_path, program_path)
    return meta, chunks


def _warn_other_source(meta: dict, table_path: str, program_path: str | None) -> None:
    source, given = str(meta.get("source", "")), os.path.basename(program_path or "")
    if program_path is not None and source and source != given:
        warnings.warn(GcodetrajWarning(f"the table was made from {source}, not from {given}: it is judged "
                                       f"against {given} all the same", SourceSpot(table_path)), stacklevel=3)
