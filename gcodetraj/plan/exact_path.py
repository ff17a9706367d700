"""Exact mode: the programmed path cut into smooth pieces, each reparameterised for a rest start.

A smooth piece is a chain of segment ranges joined C2 after an affine change of each range's
parameter (so the joined curve has continuous s', s'' in its own parameter u in [0, 1]).
Anything less (a corner, a line meeting an arc, a C1 knot of a quadratic NURBS, a programmed
stop) ends the piece: with finite jerk the machine must stop there.

Rest at the ends (METHOD.md erratum 7). The planner works in w in [0, 1] with u = g(w), where
g is the identity up to scale except in ramps of width ``e`` at both ends (class Ease), with
g'(0) = g''(0) = 0 and g'''(0) > 0, mirrored at w = 1; g is C3. The composite path
s~(w) = s(g(w)) then has s~'(0) = s~''(0) = 0, so whatever alpha(0) > 0 the motion starts at
v = s~' sqrt(alpha) = 0 and a = s~'' alpha + s~' beta = 0, with the finite jerk
alpha^1.5 s~'''(0): near the start w ~ t and u ~ t^3, the jerk-limited start of an S-curve
(an alpha that vanished there would give u ~ t^4 and waste time). alpha stays positive, so
T = int dw / sqrt(alpha) is a regular integral. The end is the mirror image.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gcodetraj.geometry.base import Dwell, PathMode, Program, Segment, Stop
from gcodetraj.geometry.spline import Spline
from gcodetraj.numerics import ROUNDING

JOIN_TOL = 1e-9  # relative mismatch of s', s'' (after rescaling) still treated as continuous
MIN_LENGTH = 1e-9  # mm; shorter segments are skipped
_MARGIN = ROUNDING  # slack on the closed-form bounds of g


@dataclass(frozen=True)
class Sub:
    """The range [u0, u1] of one programmed segment."""

    seg: Segment
    u0: float
    u1: float


@dataclass
class Chain:
    subs: list[Sub]
    dwell_after: float = 0.0
    stop_line: int = 0


class Ease:
    """u = g(w): identity up to scale, with quartic-derivative ramps of width e at both ends.

    On [0, e], with y = w / e: g'(w) = c q(y), q = 6 y^2 - 8 y^3 + 3 y^4 (q(0) = q'(0) = 0,
    q(1) = 1, q'(1) = q''(1) = 0), mirrored on [1 - e, 1]; c = 1 / (1 - 0.8 e). So g is C3,
    g ~ w^3 at the ends with g''(0) = 0 and g'''(0) = 12 c / e^2.
    """

    def __init__(self, e: float):
        if not 0.0 < e <= 0.5:
            raise ValueError(f"ramp width {e} outside (0, 0.5]")
        self.e = e
        self.c = 1.0 / (1.0 - 0.8 * e)

    def _left(self, w):
        """g, g', g'', g''' for w in [0, e] (also valid as the start of the mirror)."""
        e, c = self.e, self.c
        y = np.minimum(w, e) / e
        mid = np.maximum(w - e, 0.0)
        g = c * e * y**3 * (2.0 - 2.0 * y + 0.6 * y**2) + c * mid
        q = y**2 * (6.0 - 8.0 * y + 3.0 * y**2)
        return g, c * q, 12.0 * c / e * y * (1.0 - y) ** 2, 12.0 * c / e**2 * (1.0 - y) * (1.0 - 3.0 * y)

    def derivs(self, w) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        w = np.asarray(w, dtype=float)
        right = w > 0.5
        m = np.where(right, 1.0 - w, w)
        g, g1, g2, g3 = self._left(m)
        return (np.where(right, 1.0 - g, g), g1, np.where(right, -g2, g2), g3)

    def inverse(self, u) -> np.ndarray:
        """w with g(w) = u (bisection; g is strictly increasing inside)."""
        u = np.atleast_1d(np.asarray(u, dtype=float))
        lo, hi = np.zeros_like(u), np.ones_like(u)
        for _ in range(64):
            mid = 0.5 * (lo + hi)
            low = self.derivs(mid)[0] < u
            lo, hi = np.where(low, mid, lo), np.where(low, hi, mid)
        return 0.5 * (lo + hi)

    def bounds(self, w0: np.ndarray, w1: np.ndarray) -> np.ndarray:
        """max |g'|, |g''|, |g'''| over each [w0_k, w1_k]; shape (K, 3). Each is monotone
        between the points 0, e/3, 2e/3, e and their mirrors, so the maxima sit at the ends or
        at those points inside."""
        e = self.e
        marks = np.array([e / 3.0, 2.0 * e / 3.0, e, 1.0 - e, 1.0 - 2.0 * e / 3.0, 1.0 - e / 3.0])
        out = np.maximum(*(np.abs(np.stack(self.derivs(w)[1:], axis=1)) for w in (w0, w1)))
        at_marks = np.abs(np.stack(self.derivs(marks)[1:], axis=1))
        inside = (w0[:, None] < marks) & (marks < w1[:, None])  # (K, 6)
        for i in range(len(marks)):
            out[inside[:, i]] = np.maximum(out[inside[:, i]], at_marks[i])
        return out * (1 + _MARGIN)


class SmoothPath:
    """s~(w) = s(g(w)) over one chain; vectorised derivatives and rigorous span bounds."""

    def __init__(self, chain: Chain, ease: Ease):
        self.chain = chain
        self.subs = chain.subs
        self.ease = ease
        # m_k: d(local segment parameter)/du; C1 at joins fixes their ratios.
        m = [1.0]
        for a, b in zip(self.subs, self.subs[1:]):
            m.append(m[-1] * _speed(a, a.u1) / _speed(b, b.u0))
        widths = np.array([(s.u1 - s.u0) / mk for s, mk in zip(self.subs, m)])
        scale = widths.sum()
        self.m = np.array(m) * scale
        self.breaks = np.concatenate([[0.0], np.cumsum(widths / scale)])
        self.breaks[-1] = 1.0
        self.length = sum(_sub_length(s) for s in self.subs)

    def u_derivatives(self, u: np.ndarray) -> list[np.ndarray]:
        """[s, s', s'', s'''] of the chain in its own parameter u (no end ramps), each (len(u), 3)."""
        out = [np.zeros((len(u), 3)) for _ in range(4)]
        k = np.clip(np.searchsorted(self.breaks, u, side="right") - 1, 0, len(self.subs) - 1)
        for i in np.unique(k):
            rows = np.nonzero(k == i)[0]
            s = self.subs[i]
            loc = s.u0 + (u[rows] - self.breaks[i]) * self.m[i]
            loc = np.clip(loc, min(s.u0, s.u1), max(s.u0, s.u1))
            for r in range(4):
                out[r][rows] = s.seg.at(loc, r) * self.m[i] ** r
        return out

    def derivatives(self, w) -> list[np.ndarray]:
        """[s~, s~', s~'', s~'''] at each w, each (len(w), 3)."""
        w = np.atleast_1d(np.asarray(w, dtype=float))
        g, g1, g2, g3 = (x[:, None] for x in self.ease.derivs(w))
        u = np.clip(g[:, 0], 0.0, 1.0)
        u[w <= 0.0], u[w >= 1.0] = 0.0, 1.0
        s0, s1, s2, s3 = self.u_derivatives(u)
        return [s0, s1 * g1, s2 * g1**2 + s1 * g2, s3 * g1**3 + 3.0 * s2 * g1 * g2 + s1 * g3]

    def _u_of(self, w: np.ndarray) -> np.ndarray:
        u = np.clip(self.ease.derivs(w)[0], 0.0, 1.0)
        u[w <= 0.0], u[w >= 1.0] = 0.0, 1.0
        return u

    def bounds(self, w0, w1) -> np.ndarray:
        """True per-axis upper bounds of |s~'|, |s~''|, |s~'''| on each [w0_k, w1_k]; shape
        (K, 3 orders, 3 axes)."""
        w0, w1 = np.atleast_1d(np.asarray(w0, dtype=float)), np.atleast_1d(np.asarray(w1, dtype=float))
        u0, u1 = self._u_of(w0), self._u_of(w1)
        d = np.zeros((len(w0), 3, 3))
        for i, s in enumerate(self.subs):
            a, b = np.maximum(u0, self.breaks[i]), np.minimum(u1, self.breaks[i + 1])
            rows = np.nonzero((b > a) | ((b == a) & (a == u0) & (u0 == u1)))[0]
            if len(rows) == 0:
                continue
            ends = s.u0 + (np.stack([a[rows], b[rows]]) - self.breaks[i]) * self.m[i]
            la = np.maximum(ends.min(axis=0), min(s.u0, s.u1))
            lb = np.maximum(la, np.minimum(ends.max(axis=0), max(s.u0, s.u1)))
            scale = np.array([[self.m[i]], [self.m[i] ** 2], [self.m[i] ** 3]])
            d[rows] = np.maximum(d[rows], s.seg.derivative_bounds_over(la, lb) * scale)
        G1, G2, G3 = (x[:, None] for x in self.ease.bounds(w0, w1).T)
        d0, d1, d2 = d[:, 0], d[:, 1], d[:, 2]
        return np.stack([d0 * G1, d1 * G1**2 + d0 * G2,
                         d2 * G1**3 + 3.0 * d1 * G1 * G2 + d0 * G3], axis=1) * (1 + _MARGIN)

    def feeds(self, w0, w1) -> np.ndarray:
        """Lowest programmed feed among the segments each [w0_k, w1_k] touches (inf for rapids)."""
        u0, u1 = (self.ease.derivs(np.atleast_1d(np.asarray(w, dtype=float)))[0] for w in (w0, w1))
        touch = (self.breaks[:-1] <= u1[:, None]) & (self.breaks[1:] >= u0[:, None])  # (K, subs)
        feed = np.array([s.seg.feed for s in self.subs], dtype=float)
        return np.where(touch, feed, np.inf).min(axis=1)

    def turning(self) -> float:
        """Total tangent turning (rad), sampled: used only to choose the span count."""
        w = np.linspace(0.0, 1.0, 257)
        _, s1, _, _ = self.u_derivatives(w)
        n = np.linalg.norm(s1, axis=1, keepdims=True)
        t = s1 / np.where(n > 0, n, 1.0)
        return float(np.arccos(np.clip(np.einsum("ij,ij->i", t[1:], t[:-1]), -1, 1)).sum())


def _speed(s: Sub, u: float) -> float:
    return float(np.linalg.norm(_left_or_right(s, u, 1)))


def _left_or_right(s: Sub, u: float, order: int) -> np.ndarray:
    """Derivative at an end of the sub-range, from inside it (a spline knot has two sides)."""
    inside = np.nextafter(u, s.u0) if u == s.u1 and s.u1 > s.u0 else u
    return s.seg.at(np.array([inside]), order)[0]


def _sub_length(s: Sub) -> float:
    if s.u0 == 0.0 and s.u1 == 1.0:
        return s.seg.length
    u = np.linspace(s.u0, s.u1, 65)
    return float(np.linalg.norm(np.diff(s.seg.at(u), axis=0), axis=1).sum())


def _c2_join(a: Sub, b: Sub) -> bool:
    """Whether a then b is C2 after rescaling b's parameter so that the speeds match."""
    da, db = _left_or_right(a, a.u1, 1), _left_or_right(b, b.u0, 1)
    na, nb = float(np.linalg.norm(da)), float(np.linalg.norm(db))
    if na == 0.0 or nb == 0.0:
        return False
    k = na / nb
    if np.linalg.norm(da - db * k) > JOIN_TOL * na:
        return False
    aa, ab = _left_or_right(a, a.u1, 2), _left_or_right(b, b.u0, 2) * k * k
    scale = float(np.linalg.norm(aa) + np.linalg.norm(ab) + na * na)
    return bool(np.linalg.norm(aa - ab) <= JOIN_TOL * scale)


def _subs_of(seg: Segment) -> list[Sub]:
    """A spline is cut at knots whose multiplicity leaves it less than C2."""
    if not isinstance(seg, Spline):
        return [Sub(seg, 0.0, 1.0)]
    knots = seg.knots
    inner, counts = np.unique(knots[(knots > knots[0]) & (knots < knots[-1])], return_counts=True)
    cuts = [0.0] + [float(x) for x, c in zip(inner, counts) if c > seg.degree - 2] + [1.0]
    lo, hi = float(knots[0]), float(knots[-1])
    cuts = [(c - lo) / (hi - lo) if c not in (0.0, 1.0) else c for c in cuts]
    return [Sub(seg, a, b) for a, b in zip(cuts, cuts[1:]) if b > a]


def smooth_chains(program: Program, stop_every_block: bool = False) -> list[Chain]:
    """The program's motion as smooth chains in order; each starts and ends at rest.
    ``stop_every_block``: no chain goes past the end of a programmed block (exact stop)."""
    chains: list[Chain] = []
    open_chain = False
    for item in program.items:
        if isinstance(item, Segment):
            if item.length <= MIN_LENGTH:
                continue
            for sub in _subs_of(item):
                if open_chain and _c2_join(chains[-1].subs[-1], sub):
                    chains[-1].subs.append(sub)
                else:
                    chains.append(Chain([sub], stop_line=item.line))
                    open_chain = True
                chains[-1].stop_line = item.line
            if stop_every_block or item.control.mode is PathMode.EXACT_STOP:
                open_chain = False
        elif isinstance(item, (Dwell, Stop)) and chains:
            open_chain = False
            chains[-1].stop_line = item.line
            if isinstance(item, Dwell):
                chains[-1].dwell_after += item.seconds
    return chains
