"""Convex regions inside a planar circular arc's tolerance band, one per knot span.

An arc is planned as one clamped cubic B-spline with n control points. On knot span s the
curve lies in the convex hull of control points s .. s+3, so if those four points lie in one
convex set within the tolerance of the arc, so does the curve on that span. In the arc's plane
(angles from the arc's start in its direction of travel, c the centre, u(t) the unit vector at
angle t, R_in = R - band, R_out = R + band) that set is

    K_s = H_s ∩ D ∩ W_s (∩ A),

- H_s: the tangent half-plane of the inner circle at the span's middle angle mu_s,
  u(mu_s).(x - c) >= R_in: it holds no point of the inner disk;
- D: the outer disk |x - c| <= R_out;
- W_s: where H_s ∩ D reaches past an end of the arc (it reaches gamma = acos(R_in / R_out)
  either side of mu_s), the half-plane beyond the radial line through that end, so that K_s
  stays within the arc's angles, where the distance to the arc is |rho - R|;
- A: where the plane's axis is not pinned (a neighbour moves along it), the slab
  |n.(x - c)| <= axial, with band^2 + axial^2 <= tol^2.

So every point of K_s is within tol of the arc, and the curve on span s too. A control point
shapes up to four spans and must lie in all of their K_s: it gets their tangent rows, their end
rows, and in place of D the facets u(psi).(x - c) <= R_out cos(delta / 2) of a polygon inscribed
in the outer circle (vertices delta apart) over the angles its tangent half-planes leave inside
D, from gamma + delta before the last middle to gamma + delta after the first. Those facets
close the polygon, and each of its vertices (tangent line meets tangent line or chord, or a
chord's end on the circle) lies in D: the point is in D. The middles follow the rest-to-rest
control polygon (points on the arc at angles sweep * [0, 0, linspace(0, 1, n - 4), 1, 1]), and
n is large enough that H_s holds that polygon's points s .. s+3 (and the sub-arc between them)
with half the band to spare inward: the rest-to-rest plan is always feasible. The last control
point also keeps within JUNCTION * band of the arc's end, along and across.
"""

from __future__ import annotations

import math

import numpy as np

# The band keeps this share of the tolerance clear: rounding of the rows and the solver's slack.
BAND_MARGIN = 1e-3
# Where the plane's axis is free, this share of the tolerance goes to the axial band.
AXIAL_SHARE = 0.3
# The rest-to-rest polygon's span reaches at most this share of the band towards the inner circle.
INWARD_SHARE = 0.5
# The outer polygon's facets come at most this share of the band inside the outer circle.
OUTER_SHARE = 0.25
# The last control point stays within JUNCTION * band of the arc's end, along and across.
JUNCTION = math.sqrt(0.5)
# Rows per control point are padded to a multiple of this, so window LPs of similar arcs share a shape.
ROW_QUANTUM = 4


class ArcBand:
    """The tolerance band of a planar circular arc and its per-span regions."""

    def __init__(self, center, radius: float, e1, e2, sweep: float, tol: float, pinned: bool):
        self.center = np.asarray(center, dtype=float)
        self.radius = float(radius)
        self.e1 = np.asarray(e1, dtype=float)  # unit, centre -> start
        self.e2 = np.asarray(e2, dtype=float)  # unit, the direction of travel at the start
        self.normal = np.cross(self.e1, self.e2)
        self.sweep = float(sweep)  # > 0, rad
        self.tol = float(tol)
        self.pinned = pinned  # the coordinate along the normal is held fixed elsewhere
        usable = tol * (1.0 - BAND_MARGIN)
        self.axial = 0.0 if pinned else AXIAL_SHARE * usable
        self.band = math.sqrt(usable * usable - self.axial * self.axial)
        self.r_in, self.r_out = self.radius - self.band, self.radius + self.band
        self.gamma = math.acos(self.r_in / self.r_out)
        self.delta = 2.0 * math.acos(1.0 - OUTER_SHARE * self.band / self.r_out)
        self._rows: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}

    @staticmethod
    def spacing(radius: float, band: float) -> float:
        """The largest angle between the rest-to-rest polygon's inner points (rad)."""
        return (2.0 / 3.0) * math.acos(1.0 - INWARD_SHARE * band / radius)

    def points_needed(self) -> int:
        return 5 + math.ceil(self.sweep / self.spacing(self.radius, self.band))

    def unit(self, t) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        return np.cos(t)[..., None] * self.e1 + np.sin(t)[..., None] * self.e2

    def tangent(self, t) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        return -np.sin(t)[..., None] * self.e1 + np.cos(t)[..., None] * self.e2

    def angles(self, n: int) -> np.ndarray:
        """Angles of the rest-to-rest polygon's control points."""
        return self.sweep * np.concatenate([[0.0, 0.0], np.linspace(0.0, 1.0, n - 4), [1.0, 1.0]])

    def rest_polygon(self, n: int) -> np.ndarray:
        """Control points on the arc that the regions are built around."""
        return self.center + self.radius * self.unit(self.angles(n))

    def middles(self, n: int) -> np.ndarray:
        """mu_s of every knot span: the middle of the rest-to-rest polygon's points s .. s+3."""
        ang = self.angles(n)
        return 0.5 * (ang[:-3] + ang[3:])

    def point_rows(self, n: int, j: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Control point j's rows lo <= G x <= hi (absolute coordinates) and which of them pass
        through an end of the arc (a solver may not tighten those: the ends lie on them).

        The tangent rows of the first and last span j shapes (for a point of the outer disk,
        u(mu).(x - c) = rho cos(theta - mu) is at least its smaller end value between them); the outer facets over the angles those
        tangent half-planes leave inside the outer disk (gamma + delta beyond the last middle
        and before the first: with them the polygon is closed and each vertex is in the disk,
        see the module notes); the end rows; the axial rows."""
        mu = self.middles(n)[max(0, j - 3): min(j, n - 4) + 1]
        mu = np.unique([mu.min(), mu.max()])  # x.u(mu) is concave in between: the rest hold too
        lo_ang, hi_ang = mu.max() - self.gamma - self.delta, mu.min() + self.gamma + self.delta
        fan = np.arange(math.floor(lo_ang / self.delta), math.ceil(hi_ang / self.delta) + 1) * self.delta
        g = [self.unit(mu), self.unit(fan)]
        lo = [np.full(len(mu), self.r_in), np.full(len(fan), -np.inf)]
        hi = [np.full(len(mu), np.inf), np.full(len(fan), self.r_out * math.cos(0.5 * self.delta))]
        ends = [np.zeros(len(mu) + len(fan), bool)]
        if not self.pinned:
            g.append(self.normal[None])
            lo.append([-self.axial])
            hi.append([self.axial])
            ends.append([False])
        if mu.min() - self.gamma < 0:  # some span here reaches back past the start
            g.append(self.tangent(0.0)[None])
            lo.append([0.0])
            hi.append([np.inf])
            ends.append([True])
        if mu.max() + self.gamma > self.sweep:
            g.append(self.tangent(self.sweep)[None])
            lo.append([-np.inf])
            hi.append([0.0])
            ends.append([True])
        if j == n - 1:  # the junction: near the arc's end, along and across
            r = JUNCTION * self.band
            g.append(self.tangent(self.sweep)[None])
            lo.append([-r])
            hi.append([0.0])
            ends.append([True])
            g.append(self.unit(self.sweep)[None])
            lo.append([self.radius - r])
            hi.append([self.radius + r])
            ends.append([False])
        g = np.concatenate(g)
        shift = g @ self.center
        return g, np.concatenate(lo) + shift, np.concatenate(hi) + shift, np.concatenate(ends)

    def rows(self, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``point_rows`` of every control point: G (n, K, 3), lo, hi and the end flags (n, K),
        each point's rows padded with free rows to a common K."""
        if n not in self._rows:
            stacked = [np.column_stack(self.point_rows(n, j)) for j in range(n)]
            k = max(len(table) for table in stacked)
            k = ROW_QUANTUM * math.ceil(k / ROW_QUANTUM)
            free = np.array([[0.0, 0.0, 0.0, -np.inf, np.inf, 0.0]])
            table = np.stack([np.concatenate([t, np.repeat(free, k - len(t), axis=0)]) for t in stacked])
            self._rows[n] = (table[..., :3], table[..., 3], table[..., 4], table[..., 5] > 0.5)
        return self._rows[n]

    def contains(self, ctrl: np.ndarray, slack: float) -> bool:
        """Whether every control point lies in the regions of all of its spans (within slack)."""
        g, lo, hi, _ = self.rows(len(ctrl))
        val = np.einsum("ikx,ix->ik", g, ctrl)
        # a pinned axis has no rows (the LP fixes that coordinate): it must be the arc's own
        off_plane = np.abs((ctrl - self.center) @ self.normal) if self.pinned else np.zeros(len(ctrl))
        return bool(np.all(val >= lo - slack) and np.all(val <= hi + slack) and np.all(off_plane <= slack))

    def feed_frames(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        """Per velocity control point, the arc's tangent and inward normal where it acts."""
        ang = self.angles(n)
        mid = 0.5 * (ang[:-1] + ang[1:])
        return self.tangent(mid), -self.unit(mid)

