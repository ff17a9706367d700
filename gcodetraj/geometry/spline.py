"""Spline moves: G5 cubic and G5.1 quadratic Bezier, G5.2/G5.3 NURBS.

All are one clamped (rational) B-spline on u in [0, 1], kept internally as Bezier pieces of
homogeneous points (w P, w). Weights are positive, so every piece lies in the convex hull of
its control points: chord deviation and derivative bounds come from control points, never
from samples.
"""

from __future__ import annotations

import numpy as np

from gcodetraj.errors import ConfigError
from gcodetraj.geometry import bezier, numeric
from gcodetraj.geometry.base import ChordPiece, PathControl, Segment
from gcodetraj.spline.bspline import bezier_pieces

_BOUND_MARGIN = 1e-12  # relative slack so rounding in at() never exceeds a bound
_MAX_SPLIT_DEPTH = 60
_RATIONAL_SPLITS = 8  # sub-intervals per piece for the derivative bounds of a rational curve


def _project(hom: np.ndarray) -> np.ndarray:
    return hom[..., :3] / hom[..., 3:]


def _chord_deviation(points: np.ndarray) -> float:
    """Largest distance of the control points from the segment between the first and last."""
    a, b = points[0], points[-1]
    d = b - a
    dd = float(d @ d)
    t = np.zeros(len(points)) if dd == 0.0 else np.clip((points - a) @ d / dd, 0.0, 1.0)
    return float(np.linalg.norm(points - (a + t[:, None] * d), axis=1).max())


class Spline(Segment):
    kind = "spline"

    def __init__(self, control_points, degree: int, line: int, feed: float, control: PathControl,
                 knots=None, weights=None):
        pts = np.array(control_points, dtype=float)
        n = len(pts)
        if knots is None:
            knots = np.r_[np.zeros(degree + 1), np.ones(degree + 1)]
        knots = np.array(knots, dtype=float)
        w = np.ones(n) if weights is None else np.array(weights, dtype=float)
        if len(knots) != n + degree + 1 or len(w) != n or degree < 1:
            raise ValueError(f"{n} control points, degree {degree} and {len(knots)} knots "
                             "do not fit")
        if np.any(w <= 0.0):
            raise ValueError("spline weights must be positive")
        self._ctrl = pts
        self._w = w
        self._knots = knots
        self.degree = degree
        self.line = line
        self.feed = feed
        self.control = control
        self.rational = bool(np.ptp(w) > 0.0)
        self._breaks = np.unique(knots)
        self._pieces = bezier_pieces(np.column_stack([pts * w[:, None], w]), knots, degree)
        self._hodographs = [None] + [
            np.stack([bezier.hodograph(p, k) for p in self._pieces]) for k in (1, 2, 3)]
        self._table = None

    @property
    def start(self) -> np.ndarray:
        return self._ctrl[0]

    @property
    def end(self) -> np.ndarray:
        return self._ctrl[-1]

    @property
    def control_points(self) -> np.ndarray:
        return self._ctrl

    @property
    def weights(self) -> np.ndarray:
        return self._w

    @property
    def knots(self) -> np.ndarray:
        return self._knots

    def _homogeneous(self, u: np.ndarray, order: int) -> list[np.ndarray]:
        """Derivatives 0..order (in u) of the homogeneous curve (w P, w); each (len(u), 4)."""
        br = self._breaks
        j = np.clip(np.searchsorted(br, u, side="right") - 1, 0, len(br) - 2)
        width = br[j + 1] - br[j]
        t = (u - br[j]) / width
        out = []
        for k in range(order + 1):
            ctrl = self._pieces[j] if k == 0 else self._hodographs[k][j]
            basis = bezier.bernstein(ctrl.shape[1] - 1, t)
            out.append(np.einsum("np,npd->nd", basis, ctrl) / width[:, None] ** k)
        return out

    def at(self, u, order: int = 0) -> np.ndarray:
        u = np.atleast_1d(np.asarray(u, dtype=float))
        h = self._homogeneous(u, order)
        a = [x[:, :3] for x in h]
        w = [x[:, 3:] for x in h]
        # quotient rule for C = A / w
        c0 = a[0] / w[0]
        if order == 0:
            return c0
        c1 = (a[1] - w[1] * c0) / w[0]
        if order == 1:
            return c1
        c2 = (a[2] - 2.0 * w[1] * c1 - w[2] * c0) / w[0]
        if order == 2:
            return c2
        return (a[3] - 3.0 * w[1] * c2 - 3.0 * w[2] * c1 - w[3] * c0) / w[0]

    def _length_table(self):
        if self._table is None:
            self._table = numeric.length_table(self, self._breaks)
        return self._table

    @property
    def length(self) -> float:
        return float(self._length_table()[1][-1])

    def derivative_bounds(self, u0: float, u1: float) -> np.ndarray:
        """Per-axis bounds of |s'|, |s''|, |s'''| over [u0, u1] from control points.

        On each Bezier piece restricted to [u0, u1], write s = N / W and shift by the hull
        centre c (s - c = N~ / W with N~ = N - c W). With positive weights |s - c| <= H, the
        hull half-width, and W >= W_min, the smallest weight coefficient; from s W = N:
            |s'|   <= (|N~'|   + H |W'|) / W_min
            |s''|  <= (|N~''|  + 2 |s'| |W'| + H |W''|) / W_min
            |s'''| <= (|N~'''| + 3 |s''| |W'| + 3 |s'| |W''| + H |W'''|) / W_min
        where each |.| of N~ and W is the largest derivative control point. For equal
        weights W' = 0 and these are exactly the hodograph hulls.
        """
        if u1 <= u0:
            u = np.array([u0])
            return np.abs(np.vstack([self.at(u, k) for k in (1, 2, 3)])) * (1.0 + _BOUND_MARGIN)
        br = self._breaks
        first = int(np.clip(np.searchsorted(br, u0, side="right") - 1, 0, len(br) - 2))
        last = int(np.clip(np.searchsorted(br, u1, side="left") - 1, 0, len(br) - 2))
        out = np.zeros((3, 3))
        slack = np.zeros((3, 3))
        for j in range(first, last + 1):
            a, b = br[j], br[j + 1]
            t0, t1 = max(0.0, (u0 - a) / (b - a)), min(1.0, (u1 - a) / (b - a))
            if t1 <= t0:
                continue
            # the rational bound loosens with the interval: take it on a few sub-intervals
            cuts = np.linspace(t0, t1, _RATIONAL_SPLITS + 1) if self.rational else (t0, t1)
            for c0, c1 in zip(cuts[:-1], cuts[1:]):
                out = np.maximum(out, self._piece_bounds(j, c0, c1))
            for k in (1, 2, 3):  # rounding of the de Casteljau steps, at the piece's scale
                scale = np.abs(self._hodographs[k][j]).max() / (b - a) ** k / self._w.min()
                slack[k - 1] = np.maximum(slack[k - 1], 1e-13 * scale)
        return out * (1.0 + _BOUND_MARGIN) + slack

    def _piece_bounds(self, j: int, t0: float, t1: float) -> np.ndarray:
        """Bounds on [t0, t1] of Bezier piece j. Derivative coefficients are restricted from
        the piece's own hodographs (not differenced after restriction, which would cancel)."""
        width = self._breaks[j + 1] - self._breaks[j]
        hom = bezier.restrict(self._pieces[j], t0, t1)
        w = hom[:, 3]
        pts = hom[:, :3] / w[:, None]
        centre = 0.5 * (pts.max(axis=0) + pts.min(axis=0))
        half = 0.5 * (pts.max(axis=0) - pts.min(axis=0))
        nk, wk = [], []
        for k in (1, 2, 3):
            d = bezier.restrict(self._hodographs[k][j], t0, t1) / width**k
            nk.append(np.abs(d[:, :3] - d[:, 3:] * centre).max(axis=0))
            wk.append(float(np.abs(d[:, 3]).max()))
        w_min = float(w.min())
        b1 = (nk[0] + half * wk[0]) / w_min
        b2 = (nk[1] + 2.0 * b1 * wk[0] + half * wk[1]) / w_min
        b3 = (nk[2] + 3.0 * b2 * wk[0] + 3.0 * b1 * wk[1] + half * wk[2]) / w_min
        return np.vstack([b1, b2, b3])

    def via_points(self, n: int) -> np.ndarray:
        grid, cum = self._length_table()
        return self.at(numeric.params_at_lengths(self, grid, cum, np.linspace(0.0, cum[-1], n)))

    def chord_pieces(self, max_deviation: float) -> list[ChordPiece]:
        """Halve each Bezier piece until its control polygon is within max_deviation of its
        chord (curve inside the hull, so the chord bound is certified both ways)."""
        if max_deviation <= 0.0:
            raise ConfigError(f"chord deviation must be positive, got {max_deviation} mm")
        out = []
        br = self._breaks
        for j, piece in enumerate(self._pieces):
            stack = [(br[j], br[j + 1], piece, 0)]
            while stack:
                a, b, hom, depth = stack.pop()
                dev = _chord_deviation(_project(hom))
                if dev <= max_deviation:
                    out.append(ChordPiece(float(a), float(b), dev))
                    continue
                if depth >= _MAX_SPLIT_DEPTH:
                    raise ConfigError(f"chord deviation {max_deviation} mm is too small for the "
                                      f"spline on line {self.line}")
                left, right = bezier.split(hom, 0.5)
                mid = 0.5 * (a + b)
                stack.append((mid, b, right, depth + 1))
                stack.append((a, mid, left, depth + 1))
        return out

    def distance(self, points: np.ndarray) -> np.ndarray:
        per_piece = 16 * self.degree
        m = len(self._breaks) - 1
        samples = np.unique(np.concatenate([
            np.linspace(self._breaks[j], self._breaks[j + 1], per_piece + 1) for j in range(m)]))
        return numeric.closest_distance(self, points, samples)

    def to_json(self) -> dict:
        return {
            "line": self.line,
            "kind": "spline",
            "start": self.start.tolist(),
            "end": self.end.tolist(),
            "control_points": self._ctrl.tolist(),
            "degree": self.degree,
            "knots": self._knots.tolist(),
            "weights": self._w.tolist(),
        }

    def __repr__(self) -> str:
        return (f"Spline(degree {self.degree}, line {self.line}, {len(self._ctrl)} control points, "
                f"{self.start.tolist()} -> {self.end.tolist()})")

