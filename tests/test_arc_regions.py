"""Arc pieces (plan/arc_regions.py): every knot span's control points keep the curve within the
arc's tolerance, the rest-to-rest plan fits, and the exact check refuses points outside."""

from __future__ import annotations

import numpy as np
import pytest

from gcodetraj.config import MachineConfig, PlannerOptions
from gcodetraj.geometry.arc import Arc
from gcodetraj.geometry.base import PathControl, Program
from gcodetraj.geometry.line import Line
from gcodetraj.plan import coupled
from gcodetraj.plan.pieces import ArcPiece, build_pieces
from gcodetraj.plan.window import ChordSpline

CASES = [(3.0, 0.2, "G17", False), (3.0, 0.01, "G17", True), (10.0, 0.001, "G18", True),
         (1.0, 0.05, "G19", False), (25.0, 0.01, "G17", False)]


def arc_pieces(radius, tol, plane, with_plunge):
    """A quarter (G17) or half (G18, G19) circle; a plunge before it frees the plane's axis."""
    ia, ib, n = {"G17": (0, 1, 2), "G18": (2, 0, 1), "G19": (1, 2, 0)}[plane]
    start, end, centre = np.zeros(3), np.zeros(3), np.zeros(3)
    start[ia], end[ib] = radius, radius
    segs = [Arc.from_rotation(start, end, centre, plane, 1, 2, 1e9, PathControl())]
    if with_plunge:
        top = start.copy()
        top[n] = 2.0
        segs.insert(0, Line(top, start, 1, 1e9, PathControl()))
    prog = Program("a.nc", segs[0].start, segs)
    pieces = [p for p in build_pieces(prog, PlannerOptions(tolerance=tol)) if isinstance(p, ArcPiece)]
    assert pieces, "the arc became chords"
    return segs[-1], pieces


def inside(rows, pts, slack=0.0):
    g, lo, hi = rows
    val = pts @ g.T
    return np.all((val >= lo - slack) & (val <= hi + slack), axis=1)


def sample_rows(arc_piece, rows, at, rng, count, span):
    """Points that satisfy one control point's rows, found by rejection within span of ``at``."""
    band = arc_piece.arc
    t = at + rng.uniform(-span, span, 40 * count)
    rho = band.radius + rng.uniform(-1.2, 1.2, len(t)) * band.tol
    z = rng.uniform(-1.2, 1.2, len(t)) * band.tol * (not band.pinned)  # pinned: held in the plane
    pts = band.center + rho[:, None] * band.unit(t) + z[:, None] * band.normal
    assert span > 0
    return pts[inside(rows, pts)][:count]


@pytest.mark.parametrize("radius,tol,plane,with_plunge", CASES)
def test_span_hulls_lie_within_tolerance(radius, tol, plane, with_plunge):
    """Brute force: points that meet control point j's rows, and convex combinations of points
    of the four control points of each span, are within tol of the arc (Arc.distance)."""
    arc, pieces = arc_pieces(radius, tol, plane, with_plunge)
    rng = np.random.default_rng(1)
    for p in pieces:
        n = p.arc.points_needed()
        g, lo, hi, _ = p.arc.rows(n)
        ang = p.arc.angles(n)
        spans = [3 * p.arc.gamma] * (n - 1) + [p.arc.band / p.arc.radius]  # the last: at the junction
        samples = [sample_rows(p, (g[j], lo[j], hi[j]), ang[j], rng, 200, spans[j]) for j in range(n)]
        counts = [len(s) for s in samples]
        assert min(counts) > 20, ("a control point's region is (nearly) empty", counts)
        for j, pts in enumerate(samples):
            assert arc.distance(pts).max() <= tol, f"control point {j}"
        for s in range(n - 3):
            pick = [samples[j][rng.integers(0, len(samples[j]), 500)] for j in range(s, s + 4)]
            w = rng.dirichlet(np.ones(4), 500)
            hull = sum(w[:, [i]] * pick[i] for i in range(4))
            assert arc.distance(hull).max() <= tol, f"span {s}"


@pytest.mark.parametrize("radius,tol,plane,with_plunge", CASES)
def test_regions_cover_the_rest_polygon_and_the_sub_arcs(radius, tol, plane, with_plunge):
    """The rest-to-rest polygon meets every row, and each span's sub-arc (between its rest
    points) meets the tangent and end rows of the span, with room inward to spare."""
    _, pieces = arc_pieces(radius, tol, plane, with_plunge)
    for p in pieces:
        band = p.arc
        for n in (band.points_needed(), band.points_needed() + 5):
            assert band.contains(band.rest_polygon(n), 1e-12)  # rounding: the ends lie on their rows
            ang = band.angles(n)
            for s, mu in enumerate(band.middles(n)):
                t = np.linspace(ang[s], ang[s + 3], 50)
                arc_pts = band.center + band.radius * band.unit(t)
                assert np.all((arc_pts - band.center) @ band.unit(mu) >= band.r_in + 0.4 * band.band)


def test_exact_check_refuses_points_just_outside():
    """A rest-to-rest arc piece passes the exact check; one control point moved just past its
    outer facet, or just inside the inner tangent line, or the end past its junction, fails."""
    _, pieces = arc_pieces(3.0, 0.01, "G17", False)
    p = pieces[0]
    lim = MachineConfig().limits.to_limits()
    n = p.arc.points_needed()
    safe = coupled.rest_to_rest(p, n, lim)
    assert coupled._exact_ok(safe, p, lim)
    g, lo, hi, _ = p.arc.rows(n)
    slow = safe.duration * 3  # the limits then hold with room: only the region can fail
    refused = 0
    for j in (0, 3, n // 2, n - 1):
        for row in range(g.shape[1]):
            for bound, sign in ((hi[j, row], 1.0), (lo[j, row], -1.0)):
                if not np.isfinite(bound):
                    continue
                ctrl = safe.ctrl.copy()  # point j moved along the row's normal just past the bound
                ctrl[j] += (bound - g[j, row] @ ctrl[j] + sign * 1e-6) * g[j, row]
                assert not coupled._exact_ok(ChordSpline(ctrl, slow), p, lim), (j, row)
                refused += 1
    assert refused > 20
    end = safe.ctrl.copy()
    end[-1] += 1e-6 * p.end_dir  # past the arc's end
    assert not coupled._exact_ok(ChordSpline(end, slow), p, lim)


def test_arc_becomes_few_pieces():
    """A quarter circle of R3 at 0.01 mm: a few arc pieces instead of tens of chords."""
    _, pieces = arc_pieces(3.0, 0.01, "G17", False)
    assert len(pieces) <= 5


def test_arc_plan_is_deterministic():
    line0 = Line([0, 0, 0], [50, 0, 0], 1, 1e9, PathControl())
    arc = Arc.from_rotation([50, 0, 0], [60, 10, 0], [50, 10, 0], "G17", 1, 2, 1e9, PathControl())
    line1 = Line([60, 10, 0], [60, 50, 0], 3, 1e9, PathControl())
    prog = Program("lal.nc", line0.start, [line0, arc, line1])
    config = MachineConfig(planner=PlannerOptions(tolerance=0.01))
    first, second = (coupled.plan_coupled(prog, config).trajectory for _ in range(2))
    assert len(first.pieces) == len(second.pieces)
    for a, b in zip(first.pieces, second.pieces):
        assert a.duration == b.duration and np.array_equal(a.ctrl, b.ctrl)
