"""Sample a trajectory at the servo period into a setpoint table."""

from __future__ import annotations

import decimal
from dataclasses import dataclass, field

import numpy as np

from gcodetraj.errors import GcodetrajError
from gcodetraj.trajectory import Trajectory

CHUNK_ROWS = 1 << 17  # rows sampled, checked and written at a time: bounds the memory


class TableFormatError(GcodetrajError):
    """A setpoint table file that cannot be read: names the file and the row."""


@dataclass(frozen=True)
class Table:
    """Setpoints: t (n,), p, v, a, j (n, 3) in mm, s; line (n,) source line; meta for the header."""

    t: np.ndarray
    p: np.ndarray
    v: np.ndarray
    a: np.ndarray
    j: np.ndarray
    line: np.ndarray
    meta: dict = field(default_factory=dict)

    @classmethod
    def joined(cls, meta: dict, chunks) -> Table:
        """The table of a header and its chunks of rows (t, p, v, a, j, line), read whole."""
        parts = list(chunks)
        if not parts:  # no rows
            return cls(np.zeros(0), *(np.zeros((0, 3)) for _ in range(4)), np.zeros(0, np.int64), meta)
        return cls(*(np.concatenate([c[k] for c in parts]) for k in range(6)), meta)

    def __post_init__(self):
        n = len(self.t)
        for name in ("t", "p", "v", "a", "j", "line"):
            arr = np.asarray(getattr(self, name), dtype=np.int64 if name == "line" else float)
            want = (n,) if name in ("t", "line") else (n, 3)
            if arr.shape != want:
                raise ValueError(f"column {name} has shape {arr.shape}, expected {want}")
            object.__setattr__(self, name, arr)

    def __len__(self) -> int:
        return len(self.t)


def row_times(k, period: float, top: int) -> np.ndarray:
    """k * period for whole k, as the double nearest the decimal product (so row 9 at 1 ms is
    0.009, not 0.009000000000000001): ``period`` is taken as the decimal it prints as, m / 10^e,
    and k m / 10^e is one correctly rounded division while k m and 10^e are exact doubles.
    ``top`` bounds k over the whole table, so every row of it is made the same way."""
    k = np.asarray(k, dtype=np.int64)
    digits = decimal.Decimal(repr(float(period))).as_tuple()
    m = int("".join(map(str, digits.digits)))
    e = -digits.exponent
    if 0 <= e <= 22 and m * top < 2**53:
        return (k * m).astype(float) / 10.0**e
    return k * period  # a period without a short decimal form: the plain product


def table_rows(duration: float, period: float) -> tuple[int, int]:
    """(rows, grid rows): rows at k * period strictly before ``duration``, then ``duration``."""
    if not (np.isfinite(period) and period > 0):
        raise ValueError(f"period must be finite and > 0, got {period}")
    top = int(np.ceil(duration / period)) + 1
    near = np.arange(max(top - 4, 0), top + 1)
    grid = int(near[np.argmax(row_times(near, period, top) >= duration)])  # first k at or past the end
    return grid + 1, grid


def sample_times(duration: float, period: float, lo: int = 0, hi: int | None = None) -> np.ndarray:
    """Rows lo .. hi - 1 of the times 0, h, 2h, ... strictly before ``duration``, then ``duration``."""
    rows, grid = table_rows(duration, period)
    hi = rows if hi is None else min(hi, rows)
    k = np.arange(lo, min(hi, grid))
    t = row_times(k, period, int(np.ceil(duration / period)) + 1) if len(k) else np.empty(0)
    return np.append(t, duration) if hi == rows and lo < rows else t


def sample_chunks(traj: Trajectory, period: float, chunk_rows: int = CHUNK_ROWS):
    """The table row block by block: (t, p, v, a, j, line) of ``chunk_rows`` rows at most."""
    rows, _ = table_rows(traj.duration, period)
    for lo in range(0, rows, chunk_rows):
        t = sample_times(traj.duration, period, lo, lo + chunk_rows)
        p, v, a, j = traj.at(t)
        yield t, p, v, a, j, traj.line_at(t)


def sample(traj: Trajectory, period: float, source: str = "-") -> Table:
    """Instantaneous p, v, a, j from the B-splines at every row time (no finite differences)."""
    t = sample_times(traj.duration, period)
    p, v, a, j = traj.at(t)
    meta = {"period_s": float(period), "source": source, "motion_time_s": traj.duration}
    return Table(t, p, v, a, j, traj.line_at(t), meta)
