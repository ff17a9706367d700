"""The one protocol every piece of programmed geometry answers.

A segment is a curve s(u), u in [0, 1], in mm, machine coordinates (offsets applied).
All calls are vectorised over u. Derivatives are with respect to u, not time.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from enum import Enum

import numpy as np


class PathMode(Enum):
    """LinuxCNC path-control modes (G61, G61.1, G64)."""

    EXACT_PATH = "G61"  # follow the path exactly, stop at corners
    EXACT_STOP = "G61.1"  # stop at the end of every block
    BLEND = "G64"  # blend within a tolerance


@dataclass(frozen=True)
class PathControl:
    mode: PathMode = PathMode.BLEND
    p: float | None = None  # G64 P: blending tolerance in mm (None: the default --tol)
    q: float | None = None  # G64 Q: naive-CAM tolerance in mm


@dataclass(frozen=True)
class CertifiedChord:
    """A parameter range whose chord lies within ``deviation`` mm of the curve piece.

    The bound is certified (convex hull or closed form), not sampled: every point of the
    chord is within ``deviation`` of the curve piece and every curve point is within
    ``deviation`` of the chord.
    """

    u0: float
    u1: float
    deviation: float


class Segment(ABC):
    """A programmed move. Subclasses: Line, Arc, Spline (geometry/line.py, arc.py, spline.py)."""

    kind: str  # "rapid" | "line" | "arc" | "spline"
    line: int  # 1-based source line
    feed: float  # programmed feed in mm/s (math.inf for rapids)
    control: PathControl

    @property
    @abstractmethod
    def start(self) -> np.ndarray: ...

    @property
    @abstractmethod
    def end(self) -> np.ndarray: ...

    @abstractmethod
    def at(self, u, order: int = 0) -> np.ndarray:
        """d^order s / du^order at each u; shape (len(u), 3). order in 0..3."""

    @property
    @abstractmethod
    def length(self) -> float:
        """Arc length in mm."""

    @abstractmethod
    def derivative_bounds(self, u0: float, u1: float) -> np.ndarray:
        """True upper bounds of |s'|, |s''|, |s'''| per axis over [u0, u1]; shape (3, 3).

        Row k-1 holds order k, columns are x, y, z. Closed form for lines and arcs, derivative
        control points for splines; never taken from samples.
        """

    def derivative_bounds_over(self, u0, u1) -> np.ndarray:
        """derivative_bounds on each [u0_k, u1_k]; shape (K, 3, 3). Lines and arcs answer all
        ranges in one call (the per-call cost dominated exact mode's setup)."""
        return np.stack([self.derivative_bounds(a, b) for a, b in zip(u0, u1)])

    @abstractmethod
    def via_points(self, n: int) -> np.ndarray:
        """n points evenly spaced by arc length, both ends included; shape (n, 3)."""

    @abstractmethod
    def chord_pieces(self, max_deviation: float) -> list[CertifiedChord]:
        """Split [0, 1] so that each piece's chord deviates at most max_deviation (certified)."""

    @abstractmethod
    def distance(self, points: np.ndarray) -> np.ndarray:
        """Distance in mm from each point (shape (n, 3)) to this curve; shape (n,)."""

    @abstractmethod
    def to_json(self) -> dict:
        """The record that ``gcodetraj parse --format jsonl`` prints."""


@dataclass(frozen=True)
class Dwell:
    """G4 P: hold still for ``seconds``."""

    line: int
    seconds: float
    kind: str = "dwell"


@dataclass(frozen=True)
class Stop:
    """M0/M1/M2/M30 (and M60): the machine comes to rest here."""

    line: int
    code: str  # "M0", "M1", "M2", "M30", "M60"
    kind: str = "stop"


@dataclass(frozen=True)
class Event:
    """Non-motion words carried in program order (spindle, coolant, tool change, S, T)."""

    line: int
    code: str  # e.g. "M3", "M5", "M6", "M8", "S", "T"
    value: float | None = None
    kind: str = "event"


@dataclass
class Program:
    """The interpreted program: motion items in order, in mm, machine coordinates."""

    file: str
    start: np.ndarray
    items: list = field(default_factory=list)  # Segment | Dwell | Stop | Event
    notes: list = field(default_factory=list)  # "file:line: note: ..." (read and ignored)
    messages: list = field(default_factory=list)  # (file, line, text) of (MSG/DEBUG/PRINT,..)

    @property
    def segments(self) -> list[Segment]:
        return [i for i in self.items if isinstance(i, Segment)]
