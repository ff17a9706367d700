"""Setpoint table as NPZ: one 1-D array per CSV column, under the CSV's column names
(``t, x, y, z, vx, ..., jz`` float64, ``line`` int64), the header as JSON in ``meta`` and
``format``. ``np.load`` reads it column by column (``np.load(f)["x"]``), never the whole file.

Written column by column as it is sampled: each column streams into its own temporary file,
and the archive (stored, ZIP64, fixed timestamps, so equal tables give equal bytes) is put
together from them when the table is complete.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import zipfile

import numpy as np

from gcodetraj.emit.atomic import atomic_write, resolve, temporary
from gcodetraj.emit.sample import Table, TableFormatError
from gcodetraj.emit.table_csv import COLUMNS, FORMAT
from gcodetraj.errors import SourceSpot

FIXED_TIME = (1980, 1, 1, 0, 0, 0)
FLOATS = COLUMNS[:-1]  # t, x, y, z, vx, ... jz
HEADER_BYTES = 128  # an .npy header of a 1-D array (numpy pads it to 64 bytes)


def npz_size(rows: int, meta: dict) -> int:
    """The bytes of the archive, closely: members, their headers and the directory."""
    members = len(COLUMNS) + 2
    return rows * 8 * len(COLUMNS) + members * (HEADER_BYTES + 200) + len(json.dumps(meta)) + 2000


def write_npz(table: Table, path) -> None:
    """Write ``table`` to ``path`` atomically."""
    with npz_writer(path, table.meta) as write:
        write(table.t, table.p, table.v, table.a, table.j, table.line)


@contextlib.contextmanager
def npz_writer(path, meta: dict):
    """Yield ``write(t, p, v, a, j, line)`` for the rows chunk by chunk; the archive replaces
    ``path`` when the block ends without an error, else nothing is left."""
    real, _ = resolve(path)
    with temporary(path, real, folder=True) as folder:
        files = {name: open(os.path.join(folder, name), "wb") for name in COLUMNS}
        rows = [0]

        def write(t, p, v, a, j, line):
            block = np.column_stack([t, p, v, a, j])
            for k, name in enumerate(FLOATS):
                files[name].write(np.ascontiguousarray(block[:, k]).tobytes())
            files["line"].write(np.asarray(line, dtype="<i8").tobytes())
            rows[0] += len(t)

        try:
            yield write
        finally:
            for f in files.values():
                f.close()
        with atomic_write(path, "wb") as out, zipfile.ZipFile(out, "w", zipfile.ZIP_STORED) as zf:
            for name in COLUMNS:
                dtype = "<i8" if name == "line" else "<f8"
                with zf.open(_info(name), "w", force_zip64=True) as member:
                    np.lib.format.write_array_header_1_0(
                        member, {"descr": dtype, "fortran_order": False, "shape": (rows[0],)})
                    with open(os.path.join(folder, name), "rb") as data:
                        shutil.copyfileobj(data, member, 1 << 22)
            for name, value in (("format", FORMAT), ("meta", json.dumps(meta, sort_keys=True))):
                with zf.open(_info(name), "w", force_zip64=True) as member:
                    np.lib.format.write_array(member, np.array(value), allow_pickle=False)


def _info(name: str) -> zipfile.ZipInfo:
    return zipfile.ZipInfo(f"{name}.npy", date_time=FIXED_TIME)


def npz_chunks(path, rows: int) -> tuple[dict, object]:
    """The header of a table written by write_npz, and an iterator of its rows ``rows`` at a
    time as (t, p, v, a, j, line), read member by member from the archive: any length in
    bounded memory. Defects are a TableFormatError naming the file."""
    name = str(path)
    try:
        zf = zipfile.ZipFile(path)
        names = set(zf.namelist())
        small = {key: np.load(zf.open(f"{key}.npy"), allow_pickle=False) for key in ("format", "meta")
                 if f"{key}.npy" in names}
    except (OSError, EOFError, ValueError, zipfile.BadZipFile) as e:
        raise TableFormatError(f"cannot read the table: {e}", SourceSpot(name)) from None
    try:
        if str(small.get("format", "")) != FORMAT:
            raise TableFormatError(f"not a {FORMAT} table", SourceSpot(name))
        missing = [k for k in (*COLUMNS, "meta") if f"{k}.npy" not in names]
        if missing:
            raise TableFormatError(f"the table lacks {missing}", SourceSpot(name))
        try:
            meta = json.loads(str(small["meta"]))
            members = {key: _column(zf, key) for key in COLUMNS}
        except (ValueError, OSError, zipfile.BadZipFile) as e:
            raise TableFormatError(f"bad table contents: {e}", SourceSpot(name)) from None
        if len({n for _, n in members.values()}) != 1:
            raise TableFormatError("bad table contents: the columns differ in length", SourceSpot(name))
    except TableFormatError:
        zf.close()
        raise
    return meta, _npz_rows(zf, members, rows, name)


def _column(zf: zipfile.ZipFile, key: str):
    """An open member and its length, after its .npy header (a 1-D little-endian array)."""
    member = zf.open(f"{key}.npy")
    version = np.lib.format.read_magic(member)
    read = np.lib.format.read_array_header_1_0 if version == (1, 0) else np.lib.format.read_array_header_2_0
    shape, _, dtype = read(member)
    if len(shape) != 1 or dtype != np.dtype("<i8" if key == "line" else "<f8"):
        raise ValueError(f"{key} is not a 1-D {'int64' if key == 'line' else 'float64'} array")
    return member, shape[0]


def _npz_rows(zf, members, rows: int, name: str):
    with zf:
        total = next(iter(members.values()))[1]
        for lo in range(0, total, rows):
            count = min(rows, total - lo)
            try:
                col = {key: np.frombuffer(_read(m, 8 * count), "<i8" if key == "line" else "<f8")
                       for key, (m, _) in members.items()}
            except (OSError, EOFError, zipfile.BadZipFile) as e:
                raise TableFormatError(f"cannot read the table: {e}", SourceSpot(name)) from None
            xyz = [np.column_stack([col[c + axis] for axis in "xyz"]) for c in ("", "v", "a", "j")]
            yield (col["t"], *xyz, col["line"])


def _read(member, size: int) -> bytes:
    data = member.read(size)
    if len(data) != size:
        raise EOFError("the archive ends early")
    return data


def read_npz(path) -> Table:
    """Read a table written by write_npz whole; any defect is a TableFormatError naming the file."""
    meta, chunks = npz_chunks(path, 1 << 62)
    return Table.joined(meta, chunks)
