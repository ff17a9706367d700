"""Straight moves: G0 rapids and G1 feeds. s(u) = p0 + u (p1 - p0)."""

from __future__ import annotations

import math

import numpy as np

from gcodetraj.geometry.base import CertifiedChord, PathControl, Segment


class Line(Segment):
    __slots__ = ("_points", "_p0", "_p1", "line", "feed", "control", "kind")

    def __init__(self, start, end, line: int, feed: float, control: PathControl,
                 kind: str = "line"):
        # arrays are made on first use, so that reading a long program makes none per line
        self._points = (start, end)
        self._p0 = self._p1 = None
        self.line = line
        self.feed = feed
        self.control = control
        self.kind = kind

    @property
    def start(self) -> np.ndarray:
        if self._p0 is None:
            self._p0 = np.array(self._points[0], dtype=float)
        return self._p0

    @property
    def end(self) -> np.ndarray:
        if self._p1 is None:
            self._p1 = np.array(self._points[1], dtype=float)
        return self._p1

    @property
    def delta(self) -> np.ndarray:
        return self.end - self.start

    def at(self, u, order: int = 0) -> np.ndarray:
        u = np.atleast_1d(np.asarray(u, dtype=float))
        if order == 0:
            return self.start + u[:, None] * self.delta
        if order == 1:
            return np.broadcast_to(self.delta, (len(u), 3)).copy()
        return np.zeros((len(u), 3))

    @property
    def length(self) -> float:
        return float(math.dist(self._points[0], self._points[1]))

    def derivative_bounds(self, u0: float, u1: float) -> np.ndarray:
        out = np.zeros((3, 3))
        out[0] = np.abs(self.delta)
        return out

    def derivative_bounds_over(self, u0, u1) -> np.ndarray:
        return np.repeat(self.derivative_bounds(0.0, 1.0)[None], len(u0), axis=0)  # constant s'

    def via_points(self, n: int) -> np.ndarray:
        return self.at(np.linspace(0.0, 1.0, n))

    def chord_pieces(self, max_deviation: float) -> list[CertifiedChord]:
        return [CertifiedChord(0.0, 1.0, 0.0)]

    def distance(self, points: np.ndarray) -> np.ndarray:
        p = np.atleast_2d(np.asarray(points, dtype=float))
        d = self.delta
        dd = float(d @ d)
        t = np.zeros(len(p)) if dd == 0.0 else np.clip((p - self.start) @ d / dd, 0.0, 1.0)
        return np.linalg.norm(p - (self.start + t[:, None] * d), axis=1)

    def to_json(self) -> dict:
        return {
            "line": self.line,
            "kind": self.kind,
            "start": self.start.tolist(),
            "end": self.end.tolist(),
        }

    def __repr__(self) -> str:
        return f"Line({self.kind}, line {self.line}, {self.start.tolist()} -> {self.end.tolist()})"
