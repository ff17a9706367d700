"""The machine's per-axis kinematic limits, as one frozen value shared by every planner, the
verifier and the reports.

The programmed feed F is not here: it belongs to each block (Segment.feed) and is held per
segment by the planners and the verifier.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, eq=False)
class Limits:
    """Per-axis (x, y, z) velocity (mm/s), acceleration (mm/s^2) and jerk (mm/s^3) limits.

    Each field is a read-only float array of shape (3,); a scalar is taken for every axis.
    ``v, a, j = limits`` unpacks the three arrays."""

    vmax: np.ndarray
    amax: np.ndarray
    jmax: np.ndarray

    def __post_init__(self):
        for name in ("vmax", "amax", "jmax"):
            values = np.broadcast_to(np.asarray(getattr(self, name), dtype=float), (3,)).copy()
            values.setflags(write=False)
            object.__setattr__(self, name, values)

    def __iter__(self):
        return iter((self.vmax, self.amax, self.jmax))

    def ratios(self, v: np.ndarray, a: np.ndarray, j: np.ndarray) -> dict[str, list[float]]:
        """The largest |value| / limit per axis of (n, 3) velocity, acceleration, jerk columns."""
        return {name: (np.max(np.abs(col), axis=0) / lim).tolist()
                for name, col, lim in (("v", v, self.vmax), ("a", a, self.amax), ("j", j, self.jmax))}

    def to_json(self) -> dict[str, list[float]]:
        return {"vmax": self.vmax.tolist(), "amax": self.amax.tolist(), "jmax": self.jmax.tolist()}
