"""A piecewise B-spline trajectory in time: what the planner produces and the emitter samples.

Each piece is a clamped uniform B-spline in normalised time tau = (t - t_start) / T, so
d/dt = (1/T) d/dtau and the r-th time derivative is the r-th tau derivative over T^r.

A second kind of piece (exact mode, plan/exact_time.py: a path s(u(t)), not a B-spline in t)
is any object with ``duration``, ``line_marks`` and ``evaluate(t_local) -> (4, n, 3)``;
``Trajectory`` plays both kinds, and B-spline pieces behave exactly as before.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gcodetraj.spline.bspline import clamped_knots, derivative_control_points, nonzero_basis


@dataclass(frozen=True)
class TrajectoryPiece:
    """ctrl (n, 3) in mm, duration T in s; ``line_marks``: (tau, source line) in force from tau on."""

    ctrl: np.ndarray
    duration: float
    degree: int = 3
    line_marks: tuple[tuple[float, int], ...] = ((0.0, 0),)

    def __post_init__(self):
        ctrl = np.array(self.ctrl, dtype=float)
        ctrl.setflags(write=False)
        object.__setattr__(self, "ctrl", ctrl)
        if ctrl.ndim != 2 or ctrl.shape[1] != 3 or len(ctrl) < self.degree + 1:
            raise ValueError(f"ctrl must be (n >= {self.degree + 1}, 3), got {ctrl.shape}")
        if not np.all(np.isfinite(ctrl)):
            raise ValueError("ctrl holds a non-finite value")
        if not (np.isfinite(self.duration) and self.duration > 0):
            raise ValueError(f"duration must be finite and > 0, got {self.duration}")
        taus = [m[0] for m in self.line_marks]
        if not taus or taus[0] != 0.0 or any(b < a for a, b in zip(taus, taus[1:])) or taus[-1] > 1.0:
            raise ValueError(f"line_marks must start at tau 0 and be sorted in [0, 1]: {self.line_marks}")

    @classmethod
    def dwell(cls, point, seconds: float, line: int, degree: int = 3) -> TrajectoryPiece:
        """Hold still at ``point`` for ``seconds``."""
        return cls(np.tile(np.asarray(point, dtype=float), (degree + 1, 1)), seconds, degree, ((0.0, line),))


class Trajectory:
    """Pieces played one after the other from t = 0."""

    def __init__(self, pieces: list[TrajectoryPiece]):
        if not pieces:
            raise ValueError("a trajectory needs at least one piece")
        self.pieces = tuple(pieces)
        hi, lo = _compensated_ends([p.duration for p in self.pieces])
        # Piece k starts at breaks[k] + breaks_lo[k] (a double-double): a plain running sum is
        # off by up to half an ulp of t at every break, a jump of |v| ulp(t) / 2 in position
        # that the third differences over the period amplify past the jerk limit after hours.
        self.breaks = np.concatenate([[0.0], hi[:-1]])
        self._breaks_lo = np.concatenate([[0.0], lo[:-1]])
        self.duration = float(hi[-1] + lo[-1])
        mark_t, mark_line = [], []
        for start, p in zip(self.breaks, self.pieces):
            for tau, line in p.line_marks:
                mark_t.append(start + tau * p.duration)
                mark_line.append(line)
        self._mark_t = np.array(mark_t)
        self._mark_line = np.array(mark_line, dtype=np.int64)
        self._durations = np.array([p.duration for p in self.pieces])
        # Pieces sharing (degree, n_ctrl) share knots and operators: evaluate them together.
        shapes: dict[tuple[int, int], list[int]] = {}
        self._others = [k for k, p in enumerate(self.pieces) if not isinstance(p, TrajectoryPiece)]
        for k, p in enumerate(self.pieces):
            if not isinstance(p, TrajectoryPiece):
                continue
            shapes.setdefault((p.degree, len(p.ctrl)), []).append(k)
        self._group_of = np.full(len(self.pieces), -1, dtype=np.int64)
        self._index_in_group = np.zeros(len(self.pieces), dtype=np.int64)
        self._groups = []
        for g, ((degree, n), members) in enumerate(shapes.items()):
            self._group_of[members] = g
            self._index_in_group[members] = np.arange(len(members))
            ctrl = np.stack([self.pieces[k].ctrl for k in members])  # (m, n, 3)
            knots = clamped_knots(degree, n)
            derivs = [derivative_control_points(ctrl, knots, degree, r, axis=1) for r in range(min(degree, 3) + 1)]
            self._groups.append((degree, knots, derivs))

    def at(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Position, velocity, acceleration and jerk at each t; each (len(t), 3)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        slack = 4 * np.finfo(float).eps * max(self.duration, 1.0)
        if not np.all((t >= -slack) & (t <= self.duration + slack)):
            raise ValueError(f"t outside [0, {self.duration}]")
        k = np.clip(np.searchsorted(self.breaks, t, side="right") - 1, 0, len(self.pieces) - 1)
        local = (t - self.breaks[k]) - self._breaks_lo[k]  # t - breaks[k] is exact (Sterbenz)
        back = (local < 0.0) & (k > 0)  # just before a true start that lies below breaks[k]
        k[back] -= 1
        local[back] = (t[back] - self.breaks[k[back]]) - self._breaks_lo[k[back]]
        tau = np.clip(local / self._durations[k], 0.0, 1.0)
        tau[t >= self.duration] = 1.0  # rounding in the break times must not leave the final rest
        out = np.zeros((4, len(t), 3))
        for g, (degree, knots, derivs) in enumerate(self._groups):
            rows = np.nonzero(self._group_of[k] == g)[0]
            which = self._index_in_group[k[rows]]
            inv_t = 1.0 / self._durations[k[rows]]
            for r, cr in enumerate(derivs):
                first, values = nonzero_basis(knots[r:len(knots) - r], degree - r, tau[rows])
                active = cr[which[:, None], first[:, None] + np.arange(degree - r + 1)]
                if r == 0:  # relative to the first active point: a dwell holds exactly still
                    out[0, rows] = active[:, 0] + np.einsum("mj,mjd->md", values, active - active[:, :1])
                else:
                    out[r, rows] = np.einsum("mj,mjd->md", values, active) * (inv_t**r)[:, None]
        for i in self._others:
            rows = np.nonzero(k == i)[0]
            if len(rows):
                piece = self.pieces[i]
                out[:, rows] = piece.evaluate(np.clip(local[rows], 0.0, piece.duration))
        return out[0], out[1], out[2], out[3]

    def line_at(self, t) -> np.ndarray:
        """Source line in force at each t."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        i = np.clip(np.searchsorted(self._mark_t, t, side="right") - 1, 0, len(self._mark_t) - 1)
        return self._mark_line[i]


def _compensated_ends(durations) -> tuple[np.ndarray, np.ndarray]:
    """Running sums of ``durations`` as hi + lo pairs, exact to about ulp(hi)^2 (Neumaier)."""
    hi = np.empty(len(durations))
    lo = np.empty(len(durations))
    s, c = 0.0, 0.0
    for i, d in enumerate(durations):
        total = s + d
        c += (s - total) + d if abs(s) >= abs(d) else (d - total) + s
        s = total
        hi[i] = s + c
        lo[i] = c - (hi[i] - s)
    return hi, lo
