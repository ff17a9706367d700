"""Setpoint table as CSV, contract v1.

    # format: gcodetraj-setpoints-1
    # units: mm
    # period_s: 0.001
    # source: part.nc
    # motion_time_s: 12.345
    # <other meta keys, sorted>: <value>
    t,x,y,z,vx,vy,vz,ax,ay,az,jx,jy,jz,line
    0,1.5,...

Numbers are the shortest text that reads back to the same float64 (Python's repr), whole
numbers without ".0", negative zero as 0: lossless, locale-free and byte-for-byte stable.
"""

from __future__ import annotations

import io
import itertools
import math

import numpy as np

from gcodetraj.emit.atomic import atomic_write
from gcodetraj.emit.sample import Table, TableFormatError
from gcodetraj.errors import SourceSpot

FORMAT = "gcodetraj-setpoints-1"
COLUMNS = ("t", "x", "y", "z", "vx", "vy", "vz", "ax", "ay", "az", "jx", "jy", "jz", "line")
FIRST_KEYS = ("format", "units", "period_s", "source", "motion_time_s")
NUMERIC_KEYS = ("period_s", "motion_time_s")
CHUNK_ROWS = 20000  # bounds the memory of the formatting strings
WHOLE_ROWS = 1 << 20  # rows parsed at a time when a table is read whole


def format_numbers(values) -> list[str]:
    """Shortest round-trip text of each float64; whole numbers (and -0.0) as integers."""
    flat = np.asarray(values, dtype=float).ravel()
    if not np.all(np.isfinite(flat)):
        raise ValueError("a table holds a non-finite value")
    whole = (flat == np.trunc(flat)) & (np.abs(flat) < 2.0**53)
    out = np.empty(flat.size, dtype=object)
    out[whole] = list(map(str, flat[whole].astype(np.int64).tolist()))
    out[~whole] = list(map(repr, flat[~whole].tolist()))
    return out.tolist()


def meta_text(value) -> str:
    if isinstance(value, float):
        return format_numbers([value])[0] if math.isfinite(value) else repr(value)
    return " ".join(str(value).split("\n"))


def _header_lines(meta: dict) -> list[str]:
    missing = [k for k in ("period_s", "source", "motion_time_s") if k not in meta]
    if missing:
        raise ValueError(f"table meta lacks {missing}")
    bad = [k for k in meta if not isinstance(k, str) or not k.strip() or ":" in k or "\n" in k]
    if bad:
        raise ValueError(f"meta keys must be non-empty text without ':' or newlines: {bad}")
    fixed = {"format": FORMAT, "units": "mm"}
    keys = list(FIRST_KEYS) + sorted(k for k in meta if k not in FIRST_KEYS)
    return [f"# {k}: {meta_text(fixed[k] if k in fixed else meta[k])}\n" for k in keys]


def write_csv(table: Table, path) -> None:
    """Write ``table`` to ``path`` atomically (``-``: standard output)."""
    with atomic_write(path) as f:
        start_csv(f, table.meta)
        write_csv_rows(f, table.t, table.p, table.v, table.a, table.j, table.line)


def start_csv(f, meta: dict) -> None:
    """The header lines and the column row."""
    f.writelines(_header_lines(meta))
    f.write(",".join(COLUMNS) + "\n")


def write_csv_rows(f, t, p, v, a, j, line) -> None:
    """Rows of the table, in order; called once per chunk."""
    # Source lines are whole numbers, so they print as integers from the same float matrix.
    numeric = np.column_stack([t, p, v, a, j, line])
    row = ",".join(["%s"] * len(COLUMNS)) + "\n"
    for lo in range(0, len(numeric), CHUNK_ROWS):
        part = numeric[lo:lo + CHUNK_ROWS]
        f.write((row * len(part)) % tuple(format_numbers(part)))


def read_csv(path) -> Table:
    """Read a contract-v1 table whole; any defect is a TableFormatError naming the file and row."""
    return Table.joined(*csv_chunks(path, WHOLE_ROWS))


def csv_chunks(path, rows: int) -> tuple[dict, object]:
    """The header of a contract-v1 table, and an iterator of its rows ``rows`` at a time as
    (t, p, v, a, j, line): a table of any length is read in bounded memory. Defects are a
    TableFormatError naming the file and row (raised by the iterator for the rows)."""
    name = str(path)
    try:
        f = open(path, encoding="utf-8", newline="")
        head = []
        for text in f:
            head.append(text.rstrip("\r\n"))
            if not text.startswith("#"):
                break
    except OSError as e:
        raise TableFormatError(f"cannot read the table: {e.strerror}", SourceSpot(name)) from None
    except UnicodeDecodeError:
        raise TableFormatError("the table is not UTF-8 text", SourceSpot(name)) from None
    try:
        meta, first = _read_header(head, name)
    except TableFormatError:
        f.close()
        raise
    return meta, _csv_rows(f, name, first, rows)


def _csv_rows(f, name: str, offset: int, rows: int):
    with f:
        seen = False
        while True:
            try:
                body = [text.rstrip("\r\n") for text in itertools.islice(f, rows)]
            except UnicodeDecodeError:
                raise TableFormatError("the table is not UTF-8 text", SourceSpot(name)) from None
            if not body:
                if not seen:
                    raise TableFormatError("the table has no rows", SourceSpot(name, offset))
                return
            seen = True
            yield _parse_rows(body, offset, name)
            offset += len(body)


def _parse_rows(body: list[str], offset: int, name: str):
    try:
        data = np.loadtxt(io.StringIO("\n".join(body)), delimiter=",", ndmin=2)
    except ValueError:
        raise_bad_row(body, offset, name)
    bad = ~np.all(np.isfinite(data), axis=1) | (data[:, -1] != np.trunc(data[:, -1]))
    if data.shape[1] != len(COLUMNS) or np.any(bad):
        raise_bad_row(body, offset, name)
    return data[:, 0], data[:, 1:4], data[:, 4:7], data[:, 7:10], data[:, 10:13], data[:, 13].astype(np.int64)


def read_lines(path) -> list[str]:
    """The lines of a table file; unreadable or non-UTF-8 files are a TableFormatError."""
    try:
        with open(path, encoding="utf-8", newline="") as f:
            return f.read().splitlines()
    except OSError as e:
        raise TableFormatError(f"cannot read the table: {e.strerror}", SourceSpot(str(path))) from None
    except UnicodeDecodeError:
        raise TableFormatError("the table is not UTF-8 text", SourceSpot(str(path))) from None


def read_comment_header(lines: list[str], name: str, fmt: str) -> tuple[dict, int]:
    """The leading '# key: value' lines as a dict, and the index of the first other line."""
    meta: dict = {}
    row = 0
    while row < len(lines) and lines[row].startswith("#"):
        key, sep, value = lines[row][1:].partition(":")
        if not sep or not key.strip():
            raise TableFormatError("expected a '# key: value' line", SourceSpot(name, row + 1, 1, lines[row]))
        meta[key.strip()] = value.strip()
        row += 1
    if meta.get("format") != fmt:
        raise TableFormatError(f"not a {fmt} table (format: {meta.get('format')})", SourceSpot(name, 1))
    return meta, row


def _read_header(lines: list[str], name: str) -> tuple[dict, int]:
    meta, row = read_comment_header(lines, name, FORMAT)
    spot = SourceSpot(name, row + 1, 1, lines[row] if row < len(lines) else "")
    if meta.get("units") != "mm":
        raise TableFormatError(f"units must be mm, got {meta.get('units')}", SourceSpot(name, 1))
    for key in NUMERIC_KEYS:
        try:
            meta[key] = float(meta[key])
        except (KeyError, ValueError):
            raise TableFormatError(f"the header needs a number for '{key}'", SourceSpot(name, 1)) from None
    if "source" not in meta:
        raise TableFormatError("the header needs 'source'", SourceSpot(name, 1))
    if row >= len(lines) or lines[row].strip() != ",".join(COLUMNS):
        raise TableFormatError(f"expected the column row '{','.join(COLUMNS)}'", spot)
    del meta["format"], meta["units"]
    return meta, row + 1


def raise_bad_row(body: list[str], offset: int, name: str, columns=COLUMNS, last_is_line: bool = True):
    """Error path only: find the first row that does not hold finite numbers (and a whole line)."""
    for i, text in enumerate(body):
        cells = text.split(",")
        problem = None
        if len(cells) != len(columns):
            problem = f"expected {len(columns)} values, found {len(cells)}"
        else:
            try:
                values = [float(c) for c in cells]
            except ValueError:
                problem = "a value is not a number"
            else:
                if not all(math.isfinite(v) for v in values):
                    problem = "a value is not finite"
                elif last_is_line and values[-1] != math.trunc(values[-1]):
                    problem = "the line column is not a whole number"
        if problem:
            raise TableFormatError(problem, SourceSpot(name, offset + i + 1, 1, text))
    raise TableFormatError("the rows cannot be read", SourceSpot(name, offset + 1))
