"""Spline blocks: G5 and G5.1 Bezier moves, and the G5.2 ... G5.3 NURBS block.

The rules and messages follow rs274ngc's convert_spline and convert_nurbs
(interp_convert.cc). G5/G5.1 are XY-only there; G5.2 uses the active plane's two axes.
"""

from __future__ import annotations

from gcodetraj.gcode.modal import BlockError, unsupported
from gcodetraj.geometry.arc import PLANE_AXES
from gcodetraj.geometry.base import PathControl
from gcodetraj.geometry.spline import Spline
from gcodetraj.spline.bspline import clamped_knots

PLANE_WORDS = {"G17": ("X", "Y"), "G18": ("Z", "X"), "G19": ("Y", "Z")}


def bezier_control_points(block, start, end, scale: float, quadratic: bool, tangent, col: int):
    """Control points of a G5.1 (quadratic) or G5 (cubic) move, and the end tangent that a
    following G5 without I/J starts with (None after G5.1)."""
    has_i, has_j = block.has("I"), block.has("J")
    if quadratic:
        if not (has_i and has_j):
            raise BlockError("Must specify both I and J with G5.1", col)
        p1 = (start[0] + block.value("I") * scale, start[1] + block.value("J") * scale, start[2])
        return [start, p1, end], None
    if has_i != has_j:
        raise BlockError("Must specify both I and J, or neither", col)
    if has_i:
        p1 = (start[0] + block.value("I") * scale, start[1] + block.value("J") * scale, start[2])
    elif tangent is None:
        raise BlockError("Must specify both I and J on the first G5 of a series", col)
    else:
        p1 = (start[0] + tangent[0], start[1] + tangent[1], start[2])
    if not (block.has("P") and block.has("Q")):
        raise BlockError("Must specify both P and Q with G5", col)
    dp, dq = block.value("P") * scale, block.value("Q") * scale
    p2 = (end[0] + dp, end[1] + dq, end[2])
    return [start, p1, p2, end], (-dp, -dq)


class NurbsBlock:
    """Control points gathered from G5.2 lines; G5.3 turns them into one Spline.

    The first control point is the current position (weight: a lone P on the first line,
    else 1). The order is 3 unless an L word above 3 raises it, as in LinuxCNC.
    """

    def __init__(self, start, weight: float, line: int, plane: str):
        self.points = [tuple(start)]
        self.weights = [weight]
        self.order = 3
        self.line = line
        self.plane = plane

    def add(self, point, weight: float) -> None:
        self.points.append(tuple(point))
        self.weights.append(weight)

    def finish(self, feed: float, control: PathControl, col: int) -> Spline:
        n = len(self.points)
        if n < self.order:
            raise BlockError("You must specify a number of control points at least equal to the "
                             f"order L = {self.order}", col)
        degree = self.order - 1
        return Spline(self.points, degree, self.line, feed, control,
                      knots=clamped_knots(degree, n), weights=self.weights)


def nurbs_words(block, plane: str, have_points: bool, col: int) -> tuple[bool, float]:
    """Checks one G5.2 line; returns (has a control point, its P weight or -1)."""
    first, second = PLANE_WORDS[plane]
    has_a, has_b = block.has(first), block.has(second)
    if has_a != has_b:
        raise BlockError(f"You must specify both {first} and {second} coordinates for Control "
                         "Points", col)
    p = block.value("P", -1.0)
    if not has_a and p > 0 and have_points:
        raise BlockError(f"Can specify P without {first} and {second} only for the first "
                         "control point", col)
    if p <= 0 and (have_points or has_a):
        raise BlockError("Must specify positive weight P for every Control Point", block.col("P"))
    normal = "XYZ"[PLANE_AXES[plane][2]]
    if block.has(normal):
        raise unsupported(f"out-of-plane motion in a G5.2 NURBS block ({normal})",
                          block.col(normal))
    return has_a, p
