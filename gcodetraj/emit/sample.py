"""Sample a trajectory at the servo period into a setpoint table."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from gcodetraj.errors import GcodetrajError
from gcodetraj.trajectory import Trajectory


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


def sample_times(duration: float, period: float) -> np.ndarray:
    """0, h, 2h, ... strictly before ``duration``, then ``duration`` itself."""
    if not (np.isfinite(period) and period > 0):
        raise ValueError(f"period must be finite and > 0, got {period}")
    # i * h, not a running sum: every row time is within half an ulp of its grid value.
    grid = np.arange(int(np.ceil(duration / period)) + 1) * period
    return np.append(grid[grid < duration], duration)


def sample(traj: Trajectory, period: float, source: str = "-") -> Table:
    """Instantaneous p, v, a, j from the B-splines at every row time (no finite differences)."""
    t = sample_times(traj.duration, period)
    p, v, a, j = traj.at(t)
    meta = {"period_s": float(period), "source": source, "motion_time_s": traj.duration}
    return Table(t, p, v, a, j, traj.line_at(t), meta)
