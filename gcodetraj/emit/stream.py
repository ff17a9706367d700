"""Sample, check and write a planned trajectory chunk by chunk, so memory does not grow with
the program: ``stream_table(traj, period, check, write)``. ``table_writer`` opens the output
of a format; ``table_sizes`` estimates each format's bytes without writing (``--dry-run``,
and the free-space check before writing).
"""

from __future__ import annotations

import contextlib
import os

import numpy as np

from gcodetraj.emit.atomic import atomic_write
from gcodetraj.emit.halstreamer import write_halstreamer_rows
from gcodetraj.emit.sample import CHUNK_ROWS, sample_chunks, sample_times, table_rows
from gcodetraj.emit.table_csv import start_csv, write_csv_rows
from gcodetraj.emit.table_npz import npz_size, npz_writer
from gcodetraj.errors import GcodetrajError, SourceSpot

SIZE_SAMPLE = 2000  # rows formatted to estimate a text table's bytes per row
FREE_MARGIN = 1.05  # the estimate of a text table is within a few per cent


def stream_table(traj, period: float, check=None, write=None, chunk_rows: int | None = None) -> np.ndarray:
    """Feed every chunk of rows (CHUNK_ROWS unless given) to ``check.feed`` and ``write``;
    returns the peaks of |v|, |a|, |j| per axis, (3, 3)."""
    peaks = np.zeros((3, 3))
    for chunk in sample_chunks(traj, period, chunk_rows or CHUNK_ROWS):
        if check is not None:
            check.feed(*chunk)
        if write is not None:
            write(*chunk)
        peaks = np.maximum(peaks, [np.abs(col).max(axis=0) for col in chunk[2:5]])
    return peaks


@contextlib.contextmanager
def table_writer(path, fmt: str, meta: dict, columns=("x", "y", "z")):
    """Yield ``write(t, p, v, a, j, line)``; the table is in place when the block ends cleanly."""
    if fmt == "npz":
        with npz_writer(path, meta) as write:
            yield write
        return
    with atomic_write(path) as f:
        if fmt == "csv":
            start_csv(f, meta)
            yield lambda t, p, v, a, j, line: write_csv_rows(f, t, p, v, a, j, line)
        else:
            yield lambda t, p, v, a, j, line: write_halstreamer_rows(f, columns, p, v)


class _Counter:
    """A text sink that only counts what is written."""

    def __init__(self):
        self.chars = 0

    def write(self, text: str) -> None:
        self.chars += len(text.encode("utf-8"))

    def writelines(self, lines) -> None:
        for line in lines:
            self.write(line)


def table_sizes(traj, period: float, meta: dict, columns=("x", "y", "z")) -> dict[str, int]:
    """Bytes of the table in each format: exact for npz, from SIZE_SAMPLE rows spread over the
    table for csv and halstreamer."""
    rows, _ = table_rows(traj.duration, period)
    picks = np.unique(np.linspace(0, rows - 1, min(rows, SIZE_SAMPLE)).astype(np.int64))
    t = np.concatenate([sample_times(traj.duration, period, int(k), int(k) + 1) for k in picks])
    p, v, a, j = traj.at(t)
    line = traj.line_at(t)
    head, body, hal = _Counter(), _Counter(), _Counter()
    start_csv(head, meta)
    write_csv_rows(body, t, p, v, a, j, line)
    write_halstreamer_rows(hal, columns, p, v)
    return {"csv": head.chars + round(body.chars * rows / len(picks)),
            "npz": npz_size(rows, meta),
            "halstreamer": round(hal.chars * rows / len(picks))}


def check_free_space(path, folder: str, need: int, rows: int) -> None:
    """Refuse before writing when the output's file system lacks the room for ``need`` bytes."""
    stats = os.statvfs(folder)
    free = stats.f_bavail * stats.f_frsize
    if need * FREE_MARGIN > free:
        raise GcodetrajError(f"not enough free space in {folder}: the table needs about {size_text(need)} "
                             f"({rows:,} rows), {size_text(free)} are free", SourceSpot(os.fspath(path)))


def size_text(n: float) -> str:
    """Bytes for people: 1.2 MB."""
    for unit in ("B", "kB", "MB", "GB", "TB"):
        if n < 1000 or unit == "TB":
            return f"{n:.0f} {unit}" if unit == "B" else f"{n:.1f} {unit}"
        n /= 1000
    return ""
