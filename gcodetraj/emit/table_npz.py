"""Setpoint table as NPZ: the same columns as the CSV, float64 and int64, meta as JSON.

Written through zipfile with a fixed timestamp, so equal tables give equal bytes.
"""

from __future__ import annotations

import json
import zipfile

import numpy as np

from gcodetraj.emit.atomic import atomic_write
from gcodetraj.emit.sample import Table, TableFormatError
from gcodetraj.emit.table_csv import FORMAT
from gcodetraj.errors import SourceSpot

ARRAYS = ("t", "p", "v", "a", "j", "line")
FIXED_TIME = (1980, 1, 1, 0, 0, 0)


def write_npz(table: Table, path) -> None:
    """Write ``table`` to ``path`` atomically (``-``: standard output)."""
    arrays = {name: getattr(table, name) for name in ARRAYS}
    arrays["format"] = np.array(FORMAT)
    arrays["meta"] = np.array(json.dumps(table.meta, sort_keys=True))
    with atomic_write(path, "wb") as f, zipfile.ZipFile(f, "w", zipfile.ZIP_STORED) as zf:
        for name, arr in arrays.items():
            info = zipfile.ZipInfo(f"{name}.npy", date_time=FIXED_TIME)
            with zf.open(info, "w", force_zip64=True) as member:
                np.lib.format.write_array(member, np.asarray(arr, order="C"), allow_pickle=False)


def read_npz(path) -> Table:
    """Read a table written by write_npz; any defect is a TableFormatError naming the file."""
    name = str(path)
    try:
        with np.load(path, allow_pickle=False) as z:
            found = {key: z[key] for key in z.files}
    except (OSError, EOFError, ValueError, zipfile.BadZipFile) as e:
        raise TableFormatError(f"cannot read the table: {e}", SourceSpot(name)) from None
    if str(found.get("format", "")) != FORMAT:
        raise TableFormatError(f"not a {FORMAT} table", SourceSpot(name))
    missing = [k for k in (*ARRAYS, "meta") if k not in found]
    if missing:
        raise TableFormatError(f"the table lacks {missing}", SourceSpot(name))
    try:
        meta = json.loads(str(found["meta"]))
        return Table(*(found[k] for k in ARRAYS), meta=meta)
    except ValueError as e:
        raise TableFormatError(f"bad table contents: {e}", SourceSpot(name)) from None
