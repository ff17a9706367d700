"""The curve `gcodetraj pareto` plans along. Entry call: pareto_curve.

A single smooth feed curve (a G5.2 NURBS block) is used as it is. A chain of G1 moves is a
list of via-points (the start point, then every G1 end point) and is fitted by a degree-5
B-spline (thesis ch. 2.2, spline/fit.py); the fit's deviation from the G1 polyline is
measured, and the table is then checked against the fitted curve, the path it follows.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gcodetraj.errors import GcodetrajError, SourceSpot
from gcodetraj.geometry.base import Dwell, Program, Stop
from gcodetraj.numerics import TINY, ZERO_LENGTH_MM

CURVE_SAMPLES = 4096  # curve points measured against the polyline (the report's figure)
LINE_SAMPLES = 64  # points of each G1 move measured against the curve (certified distance)
PAUSES = ("M0", "M1", "M60")  # program stops that would halt the one motion (M2 and M30 end it)


class ParetoInputError(GcodetrajError):
    """The program is not a curve pareto can plan along."""


@dataclass
class Curve:
    seg: object  # the Spline planned along
    program: Program  # what the table is checked against: the fitted curve (a piece a G1 move), or the program
    fit: dict | None = None  # method, control points, via-points, deviation from the polyline
    u_marks: tuple = ()  # (u, source line): each G1 move from its first via-point's parameter on
    # a fit's measured distances (mm): curve samples to each move (moves, samples), each move to the curve
    to_moves: np.ndarray | None = None
    to_curve: np.ndarray | None = None


def _spot(path: str, line: int) -> SourceSpot:
    from gcodetraj.gcode.source import read_text

    lines = read_text(path).splitlines()
    return SourceSpot(path, line, 1, lines[line - 1] if 0 < line <= len(lines) else "")


def pareto_curve(program: Program, path: str, fit: str = "interpolate", n_fit: int | None = None,
                 end_rest: bool = False) -> Curve:
    """The curve of ``program``; ``end_rest`` refits a G1 chain with s' = s'' = 0 at its ends (linear baseline)."""
    pause = next((i for i in program.items if isinstance(i, Dwell) or (isinstance(i, Stop) and i.code in PAUSES)), None)
    if pause is not None:
        what = "dwell" if isinstance(pause, Dwell) else pause.code
        raise ParetoInputError(f"pareto plans one motion from rest to rest; remove the {what}", _spot(path, pause.line))
    segs = program.segments
    moving = [s for s in segs if s.length > ZERO_LENGTH_MM]
    if segs and all(s.kind == "line" for s in segs):
        return _fitted(program, path, segs, fit, n_fit, end_rest)
    if len(moving) == 1 and moving[0].kind == "spline" and len(segs) == 1:
        if end_rest:
            raise ParetoInputError("--reparam linear refits via-points with s' = s'' = 0 at the ends; give it the "
                                   "G1 chain of via-points, not a NURBS block", _spot(path, segs[0].line))
        _check_c2(moving[0], path)
        return Curve(moving[0], program)
    odd = next((s for s in segs if s.kind not in ("line", "spline")), segs[1] if len(segs) > 1 else None)
    if odd is not None and odd.kind == "rapid" and all(s.kind in ("line", "rapid") for s in segs):
        raise ParetoInputError("pareto plans from rest at the start point, and the first via-point is the start "
                               "point: drop the G0 and give the machine's position with --start X,Y,Z",
                               _spot(path, odd.line))
    kinds = ", ".join(f"{s.kind} (line {s.line})" for s in segs[:6]) + (" ..." if len(segs) > 6 else "")
    raise ParetoInputError(
        "pareto needs one smooth feed curve from the start point: a single G5.2 NURBS block, or a chain of G1 "
        f"moves (via-points) to fit; this program has {len(segs)} motion segments" + (f": {kinds}" if segs else ""),
        _spot(path, odd.line) if odd is not None else SourceSpot(path))


def require_within_tolerance(curve: Curve, program: Program, path: str, tolerance) -> None:
    """A fitted curve that is to stand for the G1 moves must stay within their tolerance
    (``tolerance(segment)``, mm), both ways; else a ParetoInputError naming the worst move."""
    segs, dist = program.segments, curve.to_moves
    tol = np.array([tolerance(s) for s in segs])
    nearest = np.argmin(dist, axis=0)
    excess = dist[nearest, np.arange(dist.shape[1])] / tol[nearest]
    back = curve.to_curve / tol
    worst_seg = int(nearest[np.argmax(excess)]) if excess.max() >= max(back) else int(np.argmax(back))
    ratio = max(float(excess.max()), float(max(back)))
    if ratio <= 1.0:
        return
    s = segs[worst_seg]
    raise ParetoInputError(
        f"the curve fitted through the via-points is {curve.fit['max_deviation_mm']:.4g} mm from the G1 moves, "
        f"beyond their tolerance ({tolerance(s):g} mm at this move): give --path fit to plan along the fitted "
        "curve as the design intent (the table records it and verify checks against that curve), or a wider "
        "--tol", _spot(path, s.line))


def _fitted(program, path, segs, method, n_fit, end_rest) -> Curve:
    from gcodetraj.geometry.spline import Spline
    from gcodetraj.spline.fit import DEGREE, FitError, fit_curve

    via = np.vstack([np.asarray(program.start, float)] + [s.end for s in segs])
    try:
        f = fit_curve(via, method, n_fit, end_rest)
    except FitError as e:
        line = segs[e.index - 1].line if e.index else segs[-1].line
        raise ParetoInputError(f"cannot fit the G1 chain: {e}", _spot(path, line)) from None
    feed = min(float(s.feed) for s in segs)
    seg = Spline(f.ctrl, DEGREE, segs[0].line, feed, segs[0].control, f.knots)
    curve_pts = seg.at(np.linspace(0.0, 1.0, CURVE_SAMPLES))
    to_moves = np.stack([s.distance(curve_pts) for s in segs])  # (moves, samples)
    to_poly = to_moves.min(axis=0)
    to_curve = seg.distance(np.vstack([s.at(np.linspace(0.0, 1.0, LINE_SAMPLES)) for s in segs]))
    worst = int(np.argmax(to_poly))
    info = {"method": method, "end_rest": end_rest, "degree": DEGREE, "n_ctrl": len(f.ctrl), "via_points": len(via),
            "max_deviation_mm": float(max(to_poly.max(), to_curve.max())),
            "curve_to_polyline_mm": float(to_poly.max()), "polyline_to_curve_mm": float(to_curve.max()),
            "worst_at_u": float(worst / (CURVE_SAMPLES - 1)),
            "via_residual_mm": float(np.max(np.linalg.norm(seg.at(f.params) - via, axis=1))),
            "sum_sq_residual_mm2": np.sum((seg.at(f.params) - via)**2, axis=0).tolist(),  # the thesis's "total error"
            "control_points": f.ctrl.tolist(), "knots": f.knots.tolist()}
    marks = tuple((float(u), s.line) for u, s in zip(f.params, segs))
    pieces = [Spline(c, DEGREE, s.line, s.feed, s.control, k) for (c, k), s in zip(_split(f, DEGREE), segs)]
    return Curve(seg, Program(program.file, program.start, pieces), info, marks, to_moves,
                 to_curve.reshape(len(segs), LINE_SAMPLES).max(axis=1))


def _split(f, p: int):
    """The fitted curve cut at the via-points' parameters into (ctrl, knots on [0, 1]) pieces, one per G1 move:
    the table's rows carry the line of the move they are on, and verify pairs each row with its own piece."""
    from gcodetraj.spline.bspline import insert_knot

    ctrl, knots = f.ctrl, np.asarray(f.knots, float)
    for u in f.params[1:-1]:
        for _ in range(p - int(np.sum(knots == u))):  # multiplicity p: the curve passes a control point there
            ctrl, knots = insert_knot(ctrl, knots, p, float(u))
    out = []
    for a, b in zip(f.params[:-1], f.params[1:]):
        ja, jb = max(int(np.searchsorted(knots, a)) - 1, 0), int(np.searchsorted(knots, b)) - 1
        inner = knots[(knots > a) & (knots < b)]
        k = (np.concatenate([[a] * (p + 1), inner, [b] * (p + 1)]) - a) / (b - a)
        out.append((ctrl[ja:jb + 1], k))
    return out


def _check_c2(seg, path: str) -> None:
    """The acceleration s'' u'^2 + s' u'' jumps where s'' does: an infinite jerk unless the tool stops there."""
    knots = np.asarray(seg.knots, float)
    inner = knots[seg.degree + 1:len(knots) - seg.degree - 1]
    scale = max(float(np.max(np.abs(seg.derivative_bounds(0.0, 1.0)[1]))), TINY)
    bad = []
    for k in np.unique(inner):
        mult = int(np.sum(inner == k))
        if seg.degree - mult >= 2:
            continue  # structurally C2
        eps = 1e-7
        lo, hi = seg.at(np.array([max(k - eps, 0.0), min(k + eps, 1.0)]), 2)
        if np.max(np.abs(hi - lo)) > 1e-4 * scale:
            bad.append(float(k))
    if bad:
        raise ParetoInputError(
            f"the curve (line {seg.line}, degree {seg.degree}) is not C2: its second derivative jumps at "
            f"u = {', '.join(f'{k:.4g}' for k in bad)}, so no finite jerk can follow it without stopping there "
            "(use a degree >= 3 NURBS, G5.2 L4 or higher, with simple knots)", _spot(path, seg.line))
