"""Circular and helical arcs (G2/G3) in the G17, G18 or G19 plane.

In plane coordinates (a, b) with normal n — G17 (x, y, z), G18 (z, x, y), G19 (y, z, x),
each right-handed — the arc is

    s(u) = c + r(u) (cos t(u) e_a + sin t(u) e_b) + h u e_n,   t(u) = t0 + sweep u,

with r(u) = r0 + (r1 - r0) u. A sweep > 0 turns counter-clockwise about +n (G3). r1 differs
from r0 only by LinuxCNC's accepted centre-format radius error: like LinuxCNC's planner, the
arc then spirals so that it still meets the programmed end point.

A G18 or G19 arc in a coordinate system rotated by G10 L2 R lies in a plane turned about Z
(LinuxCNC turns the plane's axes with the system): such an arc is built in the unturned
frame and every point and derivative is turned back about Z by ``turn`` degrees.
"""

from __future__ import annotations

import math

import numpy as np

from gcodetraj.errors import ConfigError
from gcodetraj.geometry import numeric
from gcodetraj.geometry.base import CertifiedChord, PathControl, Segment
from gcodetraj.numerics import ROUNDING

PLANE_AXES = {"G17": (0, 1, 2), "G18": (2, 0, 1), "G19": (1, 2, 0)}
TWO_PI = 2.0 * math.pi
_FULL_CIRCLE_CHORD = 1e-9  # mm; start and end closer than this make a full turn
_BOUND_MARGIN = ROUNDING  # so rounding in at() never exceeds a bound


def sweep_from_rotation(start, end, center, plane: str, rotation: int) -> float:
    """Signed sweep of LinuxCNC's ARC_FEED ``rotation`` (+n: n turns CCW, -n: CW).

    The partial turn lies in (0, 2 pi]: an arc whose end meets its start is a full circle.
    """
    ia, ib, _ = PLANE_AXES[plane]
    t0 = math.atan2(start[ib] - center[ib], start[ia] - center[ia])
    t1 = math.atan2(end[ib] - center[ib], end[ia] - center[ia])
    closed = math.hypot(end[ia] - start[ia], end[ib] - start[ib]) <= _FULL_CIRCLE_CHORD
    part = (t1 - t0) % TWO_PI if rotation > 0 else (t0 - t1) % TWO_PI
    if closed or part == 0.0:
        part = TWO_PI
    turns = abs(rotation) - 1
    sweep = part + TWO_PI * turns
    return sweep if rotation > 0 else -sweep


def _harmonic_max(p, q, t0, t1):
    """max |p cos t + q sin t| for t between t0 and t1, elementwise (exact): the amplitude if a
    peak psi + k pi lies inside, else the larger end."""
    amp = np.hypot(p, q)
    lo, hi = np.minimum(t0, t1), np.maximum(t0, t1)
    psi = np.arctan2(q, p)
    peak = (hi - lo >= math.pi) | (psi + np.ceil((lo - psi) / math.pi) * math.pi <= hi)
    return np.where(peak, amp, amp * np.maximum(np.abs(np.cos(lo - psi)), np.abs(np.cos(hi - psi))))


def _derivative_coefficients(order: int, r: float, dr: float, w: float) -> tuple[float, float]:
    """(A, B) with d^k/du^k of the in-plane part = A (cos t, sin t) + B (-sin t, cos t)."""
    if order == 1:
        return dr, r * w
    if order == 2:
        return -r * w * w, 2.0 * dr * w
    return -3.0 * dr * w * w, -r * w**3


class Arc(Segment):
    kind = "arc"
    __slots__ = ("_p0", "_p1", "_c", "plane", "sweep", "line", "feed", "control",
                 "_axes", "r0", "dr", "t0", "h", "_length", "_turn", "_start", "_end", "_center")

    def __init__(self, start, end, center, plane: str, sweep: float, line: int, feed: float,
                 control: PathControl, turn: float = 0.0):
        # _p0, _p1, _c: in the unturned frame (the machine frame unless turn is set)
        self._start = np.array(start, dtype=float)
        self._end = np.array(end, dtype=float)
        c = np.array(center, dtype=float)
        self._turn = None
        if turn:
            self._turn = (math.cos(math.radians(turn)), math.sin(math.radians(turn)))
            self._p0, self._p1, c = (self._unturned(p) for p in (self._start, self._end, c))
        else:
            self._p0, self._p1 = self._start, self._end
        ia, ib, n = self._axes = PLANE_AXES[plane]
        c[n] = self._p0[n]
        self._c = c
        self._center = self._turned(c[None, :].copy())[0] if turn else c
        self.plane = plane
        self.sweep = float(sweep)
        self.line = line
        self.feed = feed
        self.control = control
        self.r0 = math.hypot(self._p0[ia] - c[ia], self._p0[ib] - c[ib])
        self.dr = math.hypot(self._p1[ia] - c[ia], self._p1[ib] - c[ib]) - self.r0
        self.t0 = math.atan2(self._p0[ib] - c[ib], self._p0[ia] - c[ia])
        self.h = float(self._p1[n] - self._p0[n])
        self._length = None

    @classmethod
    def from_rotation(cls, start, end, center, plane: str, rotation: int, line: int,
                      feed: float, control: PathControl, turn: float = 0.0) -> "Arc":
        arc = cls(start, end, center, plane, 0.0, line, feed, control, turn)
        if turn:
            start, end, center = arc._p0, arc._p1, arc._c
        arc.sweep = sweep_from_rotation(start, end, center, plane, rotation)
        return arc

    def _unturned(self, p: np.ndarray) -> np.ndarray:
        """Points (the last axis x y z) in the unturned frame."""
        if self._turn is None:
            return p
        c, s = self._turn
        out = np.array(p, dtype=float)
        out[..., 0], out[..., 1] = c * p[..., 0] + s * p[..., 1], c * p[..., 1] - s * p[..., 0]
        return out

    def _turned(self, out: np.ndarray) -> np.ndarray:
        """Rows of points or derivatives (n x 3) of the unturned frame, turned back (in place)."""
        if self._turn is not None:
            c, s = self._turn
            x, y = out[:, 0].copy(), out[:, 1].copy()
            out[:, 0], out[:, 1] = c * x - s * y, s * x + c * y
        return out

    @property
    def start(self) -> np.ndarray:
        return self._start

    @property
    def end(self) -> np.ndarray:
        return self._end

    @property
    def center(self) -> np.ndarray:
        return self._center

    @property
    def normal(self) -> np.ndarray:
        out = np.zeros((1, 3))
        out[0, self._axes[2]] = 1.0
        return self._turned(out)[0]

    @property
    def radius(self) -> float:
        return self.r0

    def at(self, u, order: int = 0) -> np.ndarray:
        u = np.atleast_1d(np.asarray(u, dtype=float))
        ia, ib, n = self._axes
        w = self.sweep
        t = self.t0 + w * u
        r = self.r0 + self.dr * u
        cos, sin = np.cos(t), np.sin(t)
        out = np.zeros((len(u), 3))
        if order == 0:
            out[:, ia] = self._c[ia] + r * cos
            out[:, ib] = self._c[ib] + r * sin
            out[:, n] = self._p0[n] + self.h * u
            return self._turned(out)
        a, b = _derivative_coefficients(order, r, self.dr, w)
        out[:, ia] = a * cos - b * sin
        out[:, ib] = a * sin + b * cos
        if order == 1:
            out[:, n] = self.h
        return self._turned(out)

    @property
    def length(self) -> float:
        if self._length is None:
            if self.dr == 0.0:
                self._length = math.hypot(self.r0 * self.sweep, self.h)
            else:
                self._length = float(numeric.length_table(self, [0.0, 1.0])[1][-1])
        return self._length

    def derivative_bounds(self, u0: float, u1: float) -> np.ndarray:
        return self.derivative_bounds_over(np.array([u0]), np.array([u1]))[0]

    def derivative_bounds_over(self, u0, u1) -> np.ndarray:
        """Exact per-axis maxima over each [u0_k, u1_k] (up to a 1e-12 relative margin).

        Each in-plane component is A cos t + B sin t with A, B linear in r; for fixed t it is
        largest at an end of r's range, and for fixed r the harmonic maximum over the
        t-interval is exact. In a turned plane X and Y mix an in-plane and the normal axis
        of the unturned frame: |c x - s y| <= |c| max|x| + |s| max|y|, exact unless the arc
        is a helix (then the normal part is nonzero for the first derivative only).
        """
        u0, u1 = np.asarray(u0, dtype=float), np.asarray(u1, dtype=float)
        ia, ib, n = self._axes
        t_lo, t_hi = self.t0 + self.sweep * u0, self.t0 + self.sweep * u1
        out = np.zeros((len(u0), 3, 3))
        for k in (1, 2, 3):
            for r in (self.r0 + self.dr * u0, self.r0 + self.dr * u1):
                a, b = (np.broadcast_to(c, r.shape) for c in _derivative_coefficients(k, r, self.dr, self.sweep))
                amp = np.hypot(a, b) * _BOUND_MARGIN  # rounding of at(), at full amplitude
                out[:, k - 1, ia] = np.maximum(out[:, k - 1, ia], _harmonic_max(a, -b, t_lo, t_hi) + amp)
                out[:, k - 1, ib] = np.maximum(out[:, k - 1, ib], _harmonic_max(b, a, t_lo, t_hi) + amp)
        out[:, 0, n] = abs(self.h)
        if self._turn is not None:
            c, s = abs(self._turn[0]), abs(self._turn[1])
            x, y = out[..., 0].copy(), out[..., 1].copy()
            out[..., 0], out[..., 1] = c * x + s * y, s * x + c * y
        return out * (1.0 + _BOUND_MARGIN)

    def via_points(self, n: int) -> np.ndarray:
        if self.dr == 0.0:
            return self.at(np.linspace(0.0, 1.0, n))
        grid, cum = numeric.length_table(self, [0.0, 1.0])
        return self.at(numeric.params_at_lengths(self, grid, cum, np.linspace(0.0, cum[-1], n)))

    def piece_deviation(self, dt: float) -> float:
        """Certified chord deviation of any piece spanning |dt| radians.

        Compares curve and chord at the same parameter: the normal parts agree (linear in
        u), the in-plane error is at most the sagitta across the chord and r x^3/6 along it
        (x = dt/2), and a spiral adds at most its radius change over the piece.
        """
        x = 0.5 * abs(dt)
        r = max(self.r0, self.r0 + self.dr)
        sagitta = r * (1.0 - math.cos(x))
        if self.h == 0.0 and self.dr == 0.0 and x <= 0.5 * math.pi:
            return sagitta
        spiral = abs(self.dr) * abs(dt) / abs(self.sweep) if self.sweep else 0.0
        return math.hypot(sagitta, r * x**3 / 6.0) + spiral

    def chord_pieces(self, max_deviation: float) -> list[CertifiedChord]:
        """Equal-angle pieces of at most a quarter turn whose deviation is certified."""
        if max_deviation <= 0.0:
            raise ConfigError(f"chord deviation must be positive, got {max_deviation} mm")
        total = abs(self.sweep)
        r = max(self.r0, self.r0 + self.dr)
        n = max(1, math.ceil(total / (0.5 * math.pi)))
        if 0.0 < max_deviation < r:
            n = max(n, math.ceil(total / (2.0 * math.acos(1.0 - max_deviation / r))))
        while self.piece_deviation(total / n) > max_deviation:
            n = math.ceil(n * 1.1) + 1
        dev = self.piece_deviation(total / n)
        return [CertifiedChord(i / n, (i + 1) / n, dev) for i in range(n)]

    def distance(self, points: np.ndarray) -> np.ndarray:
        p = np.atleast_2d(np.asarray(points, dtype=float))
        if self.h != 0.0 or self.dr != 0.0:
            count = max(33, math.ceil(abs(self.sweep) / (math.pi / 32)) + 1)
            return numeric.closest_distance(self, p, np.linspace(0.0, 1.0, count))
        ia, ib, n = self._axes
        local = self._unturned(p)
        qa, qb, qn = local[:, ia] - self._c[ia], local[:, ib] - self._c[ib], local[:, n] - self._c[n]
        on_arc = np.hypot(np.hypot(qa, qb) - self.r0, qn)
        if abs(self.sweep) >= TWO_PI:
            return on_arc
        rel = ((np.arctan2(qb, qa) - self.t0) * math.copysign(1.0, self.sweep)) % TWO_PI
        ends = np.minimum(np.linalg.norm(p - self._start, axis=1),
                          np.linalg.norm(p - self._end, axis=1))
        return np.where(rel <= abs(self.sweep), on_arc, ends)

    def to_json(self) -> dict:
        return {
            "line": self.line,
            "kind": "arc",
            "start": self._start.tolist(),
            "end": self._end.tolist(),
            "center": self._center.tolist(),
            "normal": self.normal.tolist(),
            "sweep": self.sweep,
            "radius": self.r0,
        }

    def __repr__(self) -> str:
        return (f"Arc({self.plane}, line {self.line}, {self._start.tolist()} -> {self._end.tolist()}, "
                f"center {self._center.tolist()}, sweep {self.sweep:.6g})")
