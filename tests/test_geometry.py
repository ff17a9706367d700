"""Line, Arc and Spline against finite differences, dense samples and closed forms."""

from __future__ import annotations

import math
import os
from functools import cache
from pathlib import Path

import numpy as np
import pytest

from gcodetraj.errors import ConfigError, ProgramErrors
from gcodetraj.gcode.load import load_program
from gcodetraj.geometry.arc import Arc, sweep_from_rotation
from gcodetraj.geometry.base import PathControl
from gcodetraj.geometry.line import Line
from gcodetraj.geometry.spline import Spline
from gcodetraj.spline.bspline import clamped_knots

PC = PathControl()
U = np.linspace(0.0, 1.0, 4001)


def arc(start, end, center, plane="G17", rotation=1):
    return Arc.from_rotation(start, end, center, plane, rotation, 1, 10.0, PC)


def turned_arc(start, end, center, plane, rotation, turn):
    """An arc of the G18/G19 plane of a system rotated by ``turn`` degrees (points given in
    the unrotated frame)."""
    c, s = math.cos(math.radians(turn)), math.sin(math.radians(turn))
    start, end, center = ([c * p[0] - s * p[1], s * p[0] + c * p[1], p[2]]
                          for p in (start, end, center))
    return Arc.from_rotation(start, end, center, plane, rotation, 1, 10.0, PC, turn)


def quarter_circle_nurbs():
    """Rational quadratic Bezier: exactly the unit quarter circle from (1,0) to (0,1)."""
    return Spline([[1, 0, 2], [1, 1, 2], [0, 1, 2]], 2, 1, 10.0, PC, weights=[1, math.sqrt(0.5), 1])


def nurbs_g52():
    """A LinuxCNC-style G5.2 curve: order 3 (quadratic), weights 1 and 2, uniform knots."""
    pts = [[0, 0, 0], [0, 1, 0], [2, 2, 0], [2, 0, 0], [1, -1, 0], [0, -0.5, 0]]
    weights = [1, 1, 2, 1, 0.5, 2]
    return Spline(pts, 2, 1, 10.0, PC, knots=clamped_knots(2, len(pts)), weights=weights)


SEGMENTS = {
    "line": Line([1, 2, 3], [4, -2, 5], 1, 10.0, PC),
    "arc-g17": arc([1, 0, 0], [0, 1, 0], [0, 0, 0]),
    "helix-g17-cw-2turns": arc([1, 0, 0], [0, -1, 3], [0, 0, 0], rotation=-2),
    "helix-g18": arc([1, 5, 0], [0, 7, 1], [0, 0, 0], "G18", 1),
    "helix-g19": arc([4, 1, 0], [2, 0, -1], [0, 0, 0], "G19", -1),
    "spiral-g17": arc([1, 0, 0], [-1.02, 0, 0.5], [0, 0, 0]),
    "arc-g18-turned": turned_arc([2, 1, 0], [1, 1, 1], [1, 1, 0], "G18", -1, 30),
    "helix-g19-turned": turned_arc([1, 4, 1], [3, 2, 0], [0, 0, 0], "G19", 2, -120),
    "bezier-cubic": Spline([[0, 0, 0], [1, 2, 0], [3, 2, 0], [4, 0, 0]], 3, 1, 10.0, PC),
    "bezier-quadratic": Spline([[0, 0, 1], [2, 3, 1], [4, 0, 1]], 2, 1, 10.0, PC),
    "nurbs-circle": quarter_circle_nurbs(),
    "nurbs-g52": nurbs_g52(),
}


def finite_difference(seg, order, h=1e-5):
    u = np.linspace(0.0317, 0.9683, 38)  # away from knots, where higher derivatives jump
    f = lambda x: seg.at(x, order - 1)  # noqa: E731
    return (f(u + h) - f(u - h)) / (2 * h), seg.at(u, order)


@pytest.mark.parametrize("name", SEGMENTS)
@pytest.mark.parametrize("order", [1, 2, 3])
def test_derivatives_match_finite_differences(name, order):
    seg = SEGMENTS[name]
    numeric, exact = finite_difference(seg, order)
    scale = max(1.0, np.abs(exact).max())
    assert np.abs(numeric - exact).max() <= 1e-5 * scale


@pytest.mark.parametrize("name", SEGMENTS)
def test_ends_and_length(name):
    seg = SEGMENTS[name]
    assert np.allclose(seg.at([0.0])[0], seg.start, atol=1e-12)
    assert np.allclose(seg.at([1.0])[0], seg.end, atol=1e-12)
    pts = seg.at(np.linspace(0, 1, 200001))
    polyline = np.linalg.norm(np.diff(pts, axis=0), axis=1).sum()
    assert seg.length == pytest.approx(polyline, rel=1e-8)


def worst_ratio(seg, u0, u1, bounds):
    """Largest |derivative| over dense samples of [u0, u1] divided by its bound (per axis)."""
    u = np.linspace(u0, u1, 2001)
    worst = 0.0
    for k in (1, 2, 3):
        sampled = np.abs(seg.at(u, k)).max(axis=0)
        for axis in range(3):
            bound = bounds[k - 1, axis]
            if sampled[axis] > 0.0:
                worst = max(worst, sampled[axis] / bound if bound > 0.0 else math.inf)
    return worst


INTERVALS = [(0.0, 1.0), (0.0, 0.13), (0.31, 0.37), (0.5, 0.5001), (0.72, 1.0)]


@pytest.mark.parametrize("name", SEGMENTS)
@pytest.mark.parametrize("interval", INTERVALS)
def test_derivative_bounds_hold(name, interval):
    seg = SEGMENTS[name]
    bounds = seg.derivative_bounds(*interval)
    assert bounds.shape == (3, 3) and np.all(bounds >= 0)
    assert worst_ratio(seg, *interval, bounds) <= 1.0


@pytest.mark.parametrize("name", ["arc-g17", "helix-g18", "helix-g19", "spiral-g17",
                                  "arc-g18-turned"])
def test_arc_bounds_are_tight(name):
    """The arc bounds are the exact maxima: 2 % less would already be violated."""
    seg = SEGMENTS[name]
    for interval in INTERVALS:
        assert worst_ratio(seg, *interval, 0.98 * seg.derivative_bounds(*interval)) > 1.0


def test_wrong_spline_bound_is_caught():
    """The rational terms matter: the hodograph hull of w P alone (ignoring W') under-bounds."""
    seg = SEGMENTS["nurbs-g52"]
    bounds = seg.derivative_bounds(0.0, 1.0)
    assert worst_ratio(seg, 0.0, 1.0, bounds) <= 1.0
    # a polynomial reading of the same control points is not a bound of the rational curve
    flat = Spline(seg.control_points, 2, 1, 10.0, PC, knots=seg.knots)
    assert worst_ratio(seg, 0.0, 1.0, flat.derivative_bounds(0.0, 1.0)) > 1.0


def test_polynomial_spline_bound_is_the_hodograph_hull():
    seg = SEGMENTS["bezier-cubic"]
    b = seg.derivative_bounds(0.0, 1.0)
    # hodographs of (0,0) (1,2) (3,2) (4,0): 3 x (1,2) (2,0) (1,-2); 6 x (1,-2) (-1,-2); 6 x (-2,0)
    assert b[0, :2] == pytest.approx([6.0, 6.0], rel=1e-11)
    assert b[1, :2] == pytest.approx([6.0, 12.0], abs=1e-9)
    assert b[2, :2] == pytest.approx([12.0, 0.0], abs=1e-9)


def chord_errors(seg, piece):
    """(curve -> chord, chord -> curve) distances, densely sampled."""
    u = np.linspace(piece.u0, piece.u1, 401)
    pts = seg.at(u)
    a, b = pts[0], pts[-1]
    d = b - a
    t = np.clip((pts - a) @ d / max(d @ d, 1e-300), 0, 1)
    to_chord = np.linalg.norm(pts - (a + t[:, None] * d), axis=1).max()
    chord = a + np.linspace(0, 1, 41)[:, None] * d
    return to_chord, seg.distance(chord).max()


@pytest.mark.parametrize("name", SEGMENTS)
@pytest.mark.parametrize("tol", [0.1, 1e-3])
def test_chord_pieces_are_certified(name, tol):
    seg = SEGMENTS[name]
    pieces = seg.chord_pieces(tol)
    assert pieces[0].u0 == 0.0 and pieces[-1].u1 == 1.0
    assert all(p.u1 == q.u0 for p, q in zip(pieces, pieces[1:]))
    for piece in pieces:
        assert piece.deviation <= tol
        to_chord, to_curve = chord_errors(seg, piece)
        assert to_chord <= piece.deviation + 1e-12
        assert to_curve <= piece.deviation + 1e-9


def test_chord_pieces_of_a_circle_follow_the_sagitta():
    seg = arc([10, 0, 0], [10, 0, 0], [0, 0, 0])  # full circle, r = 10
    pieces = seg.chord_pieces(0.01)
    n = len(pieces)
    assert 10 * (1 - math.cos(math.pi / n)) <= 0.01 < 10 * (1 - math.cos(math.pi / (n - 1)))
    with pytest.raises(ConfigError):
        seg.chord_pieces(0.0)


@pytest.mark.parametrize("name", SEGMENTS)
def test_distance_against_dense_sampling(name):
    seg = SEGMENTS[name]
    rng = np.random.default_rng(7)
    lo, hi = seg.at(U).min(axis=0) - 1, seg.at(U).max(axis=0) + 1
    points = rng.uniform(lo, hi, size=(40, 3))
    dense = seg.at(np.linspace(0, 1, 50001))
    brute = np.sqrt(((points[:, None, :] - dense[None]) ** 2).sum(axis=2)).min(axis=1)
    got = seg.distance(points)
    assert np.all(got <= brute + 1e-12)  # never farther than a sampled point
    assert np.abs(got - brute).max() < 1e-6  # sampling error of the brute force only
    on_curve = seg.at(np.linspace(0, 1, 23))
    assert seg.distance(on_curve).max() < 1e-9


def test_distance_closed_forms():
    line = SEGMENTS["line"]
    assert line.distance(np.array([[1, 2, 3], [4, -2, 6], [0, 2, 3]])).tolist() == \
        pytest.approx([0.0, 1.0, math.sqrt(1 + 0)], abs=1e-12)
    a = arc([2, 0, 0], [0, 2, 0], [0, 0, 0])  # quarter circle r = 2
    got = a.distance(np.array([[0, 0, 0], [3, 3, 0], [0, -2, 1], [1, 1, 1]]))
    # centre; beyond the middle; outside the sweep (nearest end (2,0,0)); inside, off-plane
    assert got == pytest.approx([2.0, 3 * math.sqrt(2) - 2, math.hypot(2, 2, 1),
                                 math.hypot(2 - math.sqrt(2), 1)], abs=1e-12)


def test_distance_to_helix_is_accurate():
    h = SEGMENTS["helix-g17-cw-2turns"]
    u = np.linspace(0.02, 0.98, 9)
    # move off the curve along the in-plane radial direction: the distance is exact
    pts = h.at(u)
    radial = pts.copy()
    radial[:, 2] = 0
    radial /= np.linalg.norm(radial, axis=1)[:, None]
    assert h.distance(pts + 0.25 * radial) == pytest.approx(np.full(9, 0.25), abs=1e-9)


@pytest.mark.parametrize("name", ["bezier-cubic", "bezier-quadratic", "nurbs-g52"])
def test_distance_to_splines_is_accurate(name):
    """Off a planar curve along its normal, by less than the radius of curvature, the
    nearest point is the foot: the distance is known exactly."""
    seg = SEGMENTS[name]
    u = np.linspace(0.05, 0.95, 13)
    d1, d2 = seg.at(u, 1), seg.at(u, 2)
    speed = np.linalg.norm(d1, axis=1)
    curvature = np.abs(d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]) / speed**3
    normal = np.column_stack([-d1[:, 1], d1[:, 0], np.zeros(len(u))]) / speed[:, None]
    offset = 0.1 * np.minimum(1.0, 1.0 / np.maximum(curvature, 1e-9))
    got = seg.distance(seg.at(u) + offset[:, None] * normal)
    assert got == pytest.approx(offset, abs=1e-9)


def test_via_points_are_evenly_spaced_by_arc_length():
    for name in ("spiral-g17", "bezier-cubic", "nurbs-g52", "helix-g18"):
        seg = SEGMENTS[name]
        pts = seg.via_points(9)
        assert np.allclose(pts[0], seg.start) and np.allclose(pts[-1], seg.end)
        # equal arc length between neighbours (measured on a fine polyline)
        u = np.linspace(0, 1, 100001)
        dense = seg.at(u)
        cum = np.concatenate([[0], np.cumsum(np.linalg.norm(np.diff(dense, axis=0), axis=1))])
        idx = [np.argmin(np.linalg.norm(dense - p, axis=1)) for p in pts]
        assert np.diff(cum[idx]) == pytest.approx(np.full(8, seg.length / 8), rel=1e-4)


def test_a_turned_arc_lies_in_its_turned_plane():
    """G18 in a system rotated 30 degrees: the arc's plane holds Z and the turned X axis."""
    seg = SEGMENTS["arc-g18-turned"]
    normal = [-math.sin(math.radians(30)), math.cos(math.radians(30)), 0]
    assert np.allclose(seg.normal, normal)
    assert np.allclose((seg.at(U) - seg.center) @ seg.normal, 0.0, atol=1e-12)
    assert np.allclose(np.linalg.norm(seg.at(U) - seg.center, axis=1), 1.0)
    assert seg.sweep == pytest.approx(-0.5 * math.pi)  # G2 from Z+ (start) to X+ (end) about Y
    assert seg.to_json()["normal"] == pytest.approx(normal)


def test_full_circle_and_turns():
    full = arc([1, 0, 0], [1, 0, 0], [0, 0, 0], rotation=-1)
    assert full.sweep == -2 * math.pi
    assert full.length == pytest.approx(2 * math.pi)
    three = arc([1, 0, 0], [0, 1, 0], [0, 0, 0], rotation=3)  # P3: 2 full turns and a quarter
    assert three.sweep == pytest.approx(2.25 * 2 * math.pi)
    cw = sweep_from_rotation([1, 0, 0], [0, 1, 0], [0, 0, 0], "G17", -1)
    assert cw == pytest.approx(-1.5 * math.pi)
    assert np.allclose(three.at([1 / 9])[0], [0, 1, 0])  # a quarter turn is 1/9 of the sweep


@pytest.mark.parametrize("plane, start, center, quarter_ccw", [
    ("G17", [1, 0, 0], [0, 0, 0], [0, 1, 0]),  # X toward Y about +Z
    ("G18", [0, 0, 1], [0, 0, 0], [1, 0, 0]),  # Z toward X about +Y
    ("G19", [0, 1, 0], [0, 0, 0], [0, 0, 1]),  # Y toward Z about +X
])
def test_plane_orientation(plane, start, center, quarter_ccw):
    """G3 turns counter-clockwise about the plane normal: G17 +Z, G18 +Y, G19 +X."""
    a = arc(start, quarter_ccw, center, plane, rotation=1)
    assert a.sweep == pytest.approx(math.pi / 2)
    normal = {"G17": [0, 0, 1], "G18": [0, 1, 0], "G19": [1, 0, 0]}[plane]
    rec = a.to_json()
    assert rec["normal"] == normal and rec["kind"] == "arc"
    assert rec["sweep"] == pytest.approx(math.pi / 2)
    # angular velocity (start - center) x tangent points along +normal
    assert np.dot(np.cross(np.subtract(start, center), a.at([0.0], 1)[0]), normal) > 0
    cw = arc(start, quarter_ccw, center, plane, rotation=-1)
    assert cw.sweep == pytest.approx(-1.5 * math.pi)


@pytest.mark.parametrize("plane, axis", [("G17", 2), ("G18", 1), ("G19", 0)])
def test_helix_rises_along_the_normal(plane, axis):
    start = [0.0, 0.0, 0.0]
    a_ax = {"G17": 0, "G18": 2, "G19": 1}[plane]
    start[a_ax] = 2.0
    end = list(start)
    end[axis] = 5.0
    h = arc(start, end, [0, 0, 0], plane, rotation=2)  # two full turns, rising 5
    assert h.sweep == pytest.approx(4 * math.pi)
    assert h.length == pytest.approx(math.hypot(4 * math.pi * 2, 5))
    mid = h.at([0.25, 0.5])
    assert mid[:, axis] == pytest.approx([1.25, 2.5])
    assert np.linalg.norm(np.delete(mid, axis, axis=1), axis=1) == pytest.approx([2.0, 2.0])
    assert h.to_json()["center"] == [0.0, 0.0, 0.0]


def test_nurbs_with_weights_is_exact_conic():
    c = SEGMENTS["nurbs-circle"]
    pts = c.at(U)
    assert np.abs(np.hypot(pts[:, 0], pts[:, 1]) - 1).max() < 1e-14
    assert np.all(pts[:, 2] == 2.0)
    assert c.length == pytest.approx(math.pi / 2, rel=1e-12)
    far = c.distance(np.array([[0.0, 0.0, 2.0], [2.0, 2.0, 2.0]]))
    assert far == pytest.approx([1.0, 2 * math.sqrt(2) - 1])
    rec = c.to_json()
    assert rec["kind"] == "spline" and rec["control_points"][1] == [1.0, 1.0, 2.0]
    assert rec["weights"] == pytest.approx([1, math.sqrt(0.5), 1])


def test_linuxcnc_knot_convention():
    seg = SEGMENTS["nurbs-g52"]
    # LinuxCNC: n+1 = 6 points, order k = 3: knots 0 0 0 1 2 3 4 4 4, scaled to [0, 1]
    assert seg.knots.tolist() == pytest.approx([0, 0, 0, 0.25, 0.5, 0.75, 1, 1, 1])
    assert np.allclose(seg.start, [0, 0, 0]) and np.allclose(seg.end, [0, -0.5, 0])


def test_line_json_and_bounds():
    line = SEGMENTS["line"]
    assert line.to_json() == {"line": 1, "kind": "line", "start": [1.0, 2.0, 3.0],
                              "end": [4.0, -2.0, 5.0]}
    assert line.derivative_bounds(0.2, 0.4).tolist() == [[3.0, 4.0, 2.0], [0, 0, 0], [0, 0, 0]]
    assert line.length == pytest.approx(math.sqrt(29))


# ------------------------------------------------------------------ splines of the corpus

REPO = Path(__file__).resolve().parents[1]
CORPUS = Path(os.environ.get("GCODETRAJ_CORPUS", REPO.parent / "shared" / "corpus"))
G5 = CORPUS / "linuxcnc" / "nc_files" / "nurbs" / "G5"
NURBS_PROGRAMS = sorted(G5.glob("*.ngc")) if G5.is_dir() else []
NO_CORPUS = f"NURBS corpus not found at {G5} (set GCODETRAJ_CORPUS)"
SPLINE_PROGRAMS = [*NURBS_PROGRAMS, REPO / "samples" / "tut.ngc"]


@cache
def program_splines(path: Path) -> tuple:
    try:
        program = load_program(str(path))
    except ProgramErrors as e:  # Curva_Stella: LinuxCNC rejects it too (test_corpus.py)
        pytest.skip(f"{path.name} is rejected: {str(e).splitlines()[0]}")
    return tuple(s for s in program.segments if s.kind == "spline")


def corpus_spline(name: str, line: int) -> Spline:
    if not NURBS_PROGRAMS:
        pytest.skip(NO_CORPUS)
    (seg,) = [s for s in program_splines(G5 / name) if s.line == line]
    return seg


def away_from_knots(seg, u, gap):
    """The u farther than gap from every knot (a stencil there would straddle a jump)."""
    return u[np.abs(u[:, None] - np.unique(seg.knots)[None, :]).min(axis=1) > gap]


def test_distance_near_the_end_of_a_closed_nurbs():
    """trident line 17 ends where it starts: the nearest sample of a point at u = 0.998 was
    u = 0, and Newton, kept to that sample's bracket, never reached the true foot (0.529 mm
    off). Now every cell that could hold a nearer point is refined."""
    seg = corpus_spline("trident-xy-yz-zx.ngc", 17)
    assert np.allclose(seg.start, seg.end)
    u = np.array([0.0, 1e-6, 1e-3, 0.5, 0.99, 0.995, 0.998, 0.999, 0.9999, 1 - 1e-9, 1.0])
    assert seg.distance(seg.at(u)).max() <= 1e-9
    # off the curve along the normal, by less than the radius of curvature: exactly the offset
    v = np.array([0.002, 0.01, 0.5, 0.99, 0.998, 0.9995])
    d1, d2 = seg.at(v, 1), seg.at(v, 2)
    speed = np.linalg.norm(d1, axis=1)
    curvature = np.linalg.norm(np.cross(d1, d2), axis=1) / speed**3
    normal = np.column_stack([-d1[:, 1], d1[:, 0], np.zeros(len(v))]) / speed[:, None]  # XY
    offset = 0.1 * np.minimum(1.0, 1.0 / curvature)
    # to both sides; the start branch passes close by the end, so keep the offsets that no
    # other part of the curve undercuts (one side at least of each u)
    points = np.vstack([seg.at(v) + offset[:, None] * normal, seg.at(v) - offset[:, None] * normal])
    offset = np.r_[offset, offset]
    dense = seg.at(np.linspace(0, 1, 200001))
    brute = np.sqrt(((points[:, None, :] - dense[None]) ** 2).sum(axis=2)).min(axis=1)
    clear = brute >= offset - 1e-6
    assert clear.reshape(2, -1).any(axis=0).all()
    assert seg.distance(points[clear]) == pytest.approx(offset[clear], abs=1e-9)


def test_third_derivative_of_a_rational_quadratic_at_its_knots():
    """leto line 14 (weight 2 on its 4th point): c''' matches finite differences of c''
    inside every span. At a simple knot a quadratic is only C1, so c'' jumps and a stencil
    across the knot measures jump / 2h, not c'''; at() is one-sided there (the span to the
    right). c''' is 0 only on the polynomial spans: the weight-2 point acts on [0.1, 0.4],
    where the curve is rational and c''' is not 0."""
    seg = corpus_spline("leto-xy.ngc", 14)
    knots = np.unique(seg.knots)
    u = away_from_knots(seg, np.linspace(0.0, 1.0, 1001)[1:-1], 1e-4)
    h = 1e-6
    fd = (seg.at(u + h, 2) - seg.at(u - h, 2)) / (2 * h)
    exact = seg.at(u, 3)
    assert np.abs(fd - exact).max() <= 1e-6 * np.abs(exact).max()
    rational = (u > 0.1) & (u < 0.4)
    assert np.abs(exact[~rational]).max() < 1e-6
    assert np.abs(exact[rational]).max(axis=1).min() > 1.0
    for k in knots[1:-1]:
        assert seg.at(k, 3)[0] == pytest.approx(seg.at(k + 1e-9, 3)[0], rel=1e-6, abs=1e-6)
        if 0.1 <= k <= 0.4:  # c'' jumps where the weights differ
            assert np.abs(seg.at(k, 2)[0] - seg.at(np.nextafter(k, 0.0), 2)[0]).max() > 1.0
    # the bound of an interval ending on a knot covers the one-sided value at() gives there
    # (it used to cover the span to the left only: 0 for c''' on [0.05, 0.1])
    for u0, u1 in [(0.05, 0.1), (0.35, 0.4), (0.2, knots[3]), (knots[3], 0.35)]:
        bounds = seg.derivative_bounds(u0, u1)
        ends = np.stack([np.abs(seg.at([u0, u1], k)).max(axis=0) for k in (1, 2, 3)])
        assert np.all(ends <= bounds)


@pytest.mark.parametrize("path", SPLINE_PROGRAMS, ids=lambda p: p.name)
def test_corpus_splines(path):
    """Every spline of the G5 NURBS programs and samples/tut.ngc: points on the curve are at
    distance 0, points off it never farther than a dense sample; derivatives match central
    differences away from knots; derivative_bounds bound dense samples."""
    if path.parent == G5 and not NURBS_PROGRAMS:
        pytest.skip(NO_CORPUS)
    splines = program_splines(path)
    assert splines
    rng = np.random.default_rng(11)
    for seg in splines:
        knots = np.unique(seg.knots)
        # on the curve: random u, and near and at both ends
        u = np.r_[rng.uniform(0, 1, 300), 0.0, 1.0, rng.uniform(0, 1e-3, 10),
                  1 - rng.uniform(0, 1e-3, 10)]
        assert seg.distance(seg.at(u)).max() <= 1e-9, seg
        # off the curve, against a dense polyline of it
        dense = seg.at(np.linspace(0, 1, 20001))
        lo, hi = dense.min(axis=0), dense.max(axis=0)
        pad = 0.2 * np.maximum(hi - lo, 1.0)
        points = np.vstack([rng.uniform(lo - pad, hi + pad, size=(15, 3)),
                            seg.at(rng.uniform(0, 1, 15)) + rng.normal(size=(15, 3)) * pad / 20])
        brute = np.sqrt(((points[:, None, :] - dense[None]) ** 2).sum(axis=2)).min(axis=1)
        got = seg.distance(points)
        assert np.all(got <= brute + 1e-12) and np.all(got >= brute - 1e-3 * pad.max()), seg
        # derivatives against central differences, stencils clear of the knots
        width = np.diff(knots).min()
        h = 1e-4 * width
        v = away_from_knots(seg, rng.uniform(0, 1, 200), 2 * h)
        for k in (0, 1, 2):
            fd = (seg.at(v + h, k) - seg.at(v - h, k)) / (2 * h)
            exact = seg.at(v, k + 1)
            assert np.abs(fd - exact).max() <= 1e-6 * max(1.0, np.abs(exact).max()), (seg, k)
        # derivative bounds: random intervals, ones ending or starting on a knot, a point
        inner = knots[1:-1] if len(knots) > 2 else np.array([0.5])
        intervals = [(0.0, 1.0), *(tuple(np.sort(rng.uniform(0, 1, 2))) for _ in range(4)),
                     (max(0.0, inner[0] - 0.3 * width), inner[0]),
                     (inner[-1], min(1.0, inner[-1] + 0.3 * width)), (inner[0], inner[0])]
        for interval in intervals:
            bounds = seg.derivative_bounds(*interval)
            assert worst_ratio(seg, *interval, bounds) <= 1.0, (seg, interval)


@pytest.mark.parametrize("ctrl", [
    [[0, 0, 0], [1, 0, 0], [0, 0, 0]],  # out and straight back: speed 0 at the turn
    [[0, 0, 0], [1, 1, 0], [0, 1, 0], [1, 0, 0]],  # a cusp
    [[0, 0, 0], [2, 2, 0], [-1, 2, 0], [1, 0, 0]],  # a loop
], ids=["back", "cusp", "loop"])
def test_distance_to_curves_that_double_back(ctrl):
    seg = Spline(ctrl, len(ctrl) - 1, 1, 10.0, PC)
    rng = np.random.default_rng(3)
    assert seg.distance(seg.at(rng.uniform(0, 1, 500))).max() <= 1e-9
    dense = seg.at(np.linspace(0, 1, 20001))
    points = rng.uniform(dense.min(axis=0) - 0.5, dense.max(axis=0) + 0.5, size=(60, 3))
    brute = np.sqrt(((points[:, None, :] - dense[None]) ** 2).sum(axis=2)).min(axis=1)
    got = seg.distance(points)
    assert np.all(got <= brute + 1e-12) and np.abs(got - brute).max() < 1e-5
