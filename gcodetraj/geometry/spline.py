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
from gcodetraj.geometry.base import CertifiedChord, PathControl, Segment
from gcodetraj.numerics import ROUNDING
from gcodetraj.spline.bspline import bezier_pieces

_BOUND_MARGIN = ROUNDING  # so rounding in at() never exceeds a bound
_MAX_SPLIT_DEPTH = 60
_RATIONAL_SPLITS = 8  # sub-intervals per piece for the derivative bounds of a rational curve
# distance cells: every control-polygon leg within this angle of the cell's chord ...
_CELL_COS = float(np.cos(np.radians(10.0)))
_CELLS_PER_LENGTH = 64  # ... and each cell's polygon at most 1/64 of the whole polygon's length
_MAX_CELL_DEPTH = 40  # halvings of one Bezier piece (only a cusp needs that many)


def _project(hom: np.ndarray) -> np.ndarray:
    return hom[..., :3] / hom[..., 3:]


def _polygon_length(points: np.ndarray) -> np.ndarray:
    """Control-polygon lengths of many pieces (k, n, 3) -> (k,): bounds of their arc length."""
    return np.linalg.norm(np.diff(points, axis=1), axis=2).sum(axis=1)


def _chord_deviations(points: np.ndarray) -> np.ndarray:
    """_chord_deviation of many pieces at once: points (k, n, 3) -> (k,)."""
    a, d = points[:, :1], points[:, -1:] - points[:, :1]
    dd = (d * d).sum(axis=2)
    t = np.clip(np.divide(((points - a) * d).sum(axis=2), dd, out=np.zeros(points.shape[:2]),
                          where=dd > 0), 0.0, 1.0)
    return np.linalg.norm(points - (a + t[:, :, None] * d), axis=2).max(axis=1)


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
        self._cells = None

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

    def _jet(self, u: np.ndarray, order: int) -> list[np.ndarray]:
        """Derivatives 0..order of the curve at each u; each (len(u), 3).

        Inside a knot span the quotient rule of C = A / w. At an interior knot the span to the
        right is used (one-sided: a degree-p curve is only C^(p-1) at a simple knot, so orders
        p and up jump there); u = 1 uses the last span. Orders above the degree vanish only
        for equal weights: a rational span has non-zero derivatives of every order.
        """
        h = self._homogeneous(u, order)
        a = [x[:, :3] for x in h]
        w = [x[:, 3:] for x in h]
        c = [a[0] / w[0]]
        if order >= 1:
            c.append((a[1] - w[1] * c[0]) / w[0])
        if order >= 2:
            c.append((a[2] - 2.0 * w[1] * c[1] - w[2] * c[0]) / w[0])
        if order >= 3:
            c.append((a[3] - 3.0 * w[1] * c[2] - 3.0 * w[2] * c[1] - w[3] * c[0]) / w[0])
        return c

    def at(self, u, order: int = 0) -> np.ndarray:
        if not 0 <= order <= 3:
            raise ValueError(f"derivative order {order} outside 0..3")
        u = np.atleast_1d(np.asarray(u, dtype=float))
        return self._jet(u, order)[order]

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
        # at() is one-sided at a knot: u1 on an interior knot is evaluated on the span to its
        # right, which the spans above do not cover
        ends = np.array([u0, u1])
        exact = np.abs(np.stack(self._jet(ends, 3)[1:])).max(axis=1)
        return np.maximum(out, exact) * (1.0 + _BOUND_MARGIN) + slack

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

    def chord_pieces(self, max_deviation: float) -> list[CertifiedChord]:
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
                    out.append(CertifiedChord(float(a), float(b), dev))
                    continue
                if depth >= _MAX_SPLIT_DEPTH:
                    raise ConfigError(f"chord deviation {max_deviation} mm is too small for the "
                                      f"spline on line {self.line}")
                left, right = bezier.split(hom, 0.5)
                mid = 0.5 * (a + b)
                stack.append((mid, b, right, depth + 1))
                stack.append((a, mid, left, depth + 1))
        return out

    def _distance_cells(self):
        """Parameters cutting the curve into nearly straight cells, with certified bounds.

        Each Bezier piece is halved (de Casteljau, all pieces at once) until every leg of a
        cell's control polygon is within 10 degrees of its chord and the polygon is at most
        1/64 of the whole polygon's length. By variation diminishing the cell then cannot
        turn or double back by more than that, and (positive weights) it lies in the hull of
        its control points, so the polygon length bounds its arc length and the control
        points' largest distance from the chord bounds its distance from the chord.
        Returns (grid, lengths, widths).
        """
        if self._cells is not None:
            return self._cells
        br = self._breaks
        hom = np.asarray(self._pieces, dtype=float)
        pts = _project(hom)
        total = float(_polygon_length(pts).sum())
        scale = float(np.abs(self._ctrl).max(initial=0.0))
        tiny = ROUNDING * max(1.0, scale)
        max_len = total / _CELLS_PER_LENGTH
        a, b = br[:-1].astype(float), br[1:].astype(float)
        found = []
        for depth in range(_MAX_CELL_DEPTH + 1):
            pts = _project(hom)
            legs = np.diff(pts, axis=1)
            lengths = np.linalg.norm(legs, axis=2)
            poly = lengths.sum(axis=1)
            chord = pts[:, -1] - pts[:, 0]
            clen = np.linalg.norm(chord, axis=1)
            along = (legs * chord[:, None, :]).sum(axis=2)
            straight = (clen > 0.0) & np.all(along >= _CELL_COS * lengths * clen[:, None], axis=1)
            done = (poly <= tiny) | (straight & (poly <= max_len)) | (depth == _MAX_CELL_DEPTH)
            found.append((a[done], poly[done], _chord_deviations(pts[done])))
            if np.all(done):
                break
            left, right = bezier.halves(hom[~done])
            mid = 0.5 * (a[~done] + b[~done])
            hom = np.concatenate([left, right])
            a, b = np.concatenate([a[~done], mid]), np.concatenate([mid, b[~done]])
        u0 = np.concatenate([f[0] for f in found])
        order = np.argsort(u0, kind="stable")
        grid = np.append(u0[order], br[-1])
        lengths = np.concatenate([f[1] for f in found])[order]
        widths = np.concatenate([f[2] for f in found])[order]
        # rounding of the subdivision, at the curve's scale
        self._cells = (grid, lengths * (1.0 + 1e-9) + tiny, widths + tiny)
        return self._cells

    def distance(self, points: np.ndarray) -> np.ndarray:
        """Nearest distance to the curve: certified cells (see _distance_cells), then
        safeguarded Newton in every cell whose lower bound does not exceed the nearest cell
        end (numeric.closest_distance); u is kept in [0, 1] and the end points count."""
        grid, lengths, widths = self._distance_cells()
        return numeric.closest_distance(self, points, grid, cell_length=lengths,
                                        cell_width=widths, jet=lambda u: self._jet(u, 2))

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

