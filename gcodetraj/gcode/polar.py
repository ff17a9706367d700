"""Polar coordinates: the ``@`` (distance) and ``^`` (angle in degrees, counter-clockwise from
+X) words, as rs274ngc reads them (enhance_block, find_ends, convert_cycle_xy).

They give a move's end point in the XY plane of the active coordinate system, in program
units: in G90 around the system's origin, a missing word taken from the current point; in
G91 they stretch (@) and then turn (^) the current point's vector about the origin. They are
for motion in G17 only and never share a block with X or Y. A word given twice counts
with its last value, as in LinuxCNC.
"""

from __future__ import annotations

import math

from gcodetraj.gcode.modal import Block, BlockError

AT_ORIGIN_G91 = "Incremental motion with polar coordinates is indeterminate when at the origin"
TURN_AT_ORIGIN_G91 = "G91 motion with polar coordinates is indeterminate when at the origin"


def polar_col(b: Block) -> int:
    """Column of the block's first polar word."""
    return min(b.words[w][1] for w in "@^" if w in b.words)


def check_polar(b: Block, plane: str) -> None:
    """The rules LinuxCNC checks before anything else of the block (in the plane in force
    before the block's own plane word)."""
    if plane != "G17":
        raise BlockError("Cannot use polar coordinate except in G17 plane", polar_col(b))
    for axis in "XY":
        if axis in b.words:
            raise BlockError(f"Cannot specify both polar coordinate and {axis} word",
                             b.col(axis))


def polar_xy(b: Block, x: float, y: float, incremental: bool) -> tuple[float, float]:
    """End point (x, y) of a polar move from the current point (x, y), program units."""
    w, col = b.words, polar_col(b)
    if not incremental:
        if "@" in w and "^" in w:
            return _point(w["@"][0], _radians(w["^"][0]))
        if "@" in w:
            if x == 0.0 and y == 0.0:
                raise BlockError("Must specify angle in polar coordinate if at the origin", col)
            return _point(w["@"][0], math.atan2(y, x))
        return _point(math.hypot(y, x), _radians(w["^"][0]))
    if "@" in w:
        x, y = polar_step(x, y, w["@"][0], 0.0, AT_ORIGIN_G91, col)
    if "^" in w:
        x, y = polar_step(x, y, 0.0, w["^"][0], TURN_AT_ORIGIN_G91, col)
    return x, y


def polar_step(x: float, y: float, stretch: float, turn: float, message: str,
               col: int) -> tuple[float, float]:
    """The point (x, y) moved ``stretch`` away from the origin, then turned ``turn`` degrees."""
    if x == 0.0 and y == 0.0:
        raise BlockError(message, col)
    return _point(math.hypot(y, x) + stretch, math.atan2(y, x) + _radians(turn))


def cycle_xy(b: Block, x: float, y: float) -> tuple[float, float]:
    """A G90 canned cycle's hole position from its polar words (convert_cycle_xy: no check
    at the origin, the angle there is 0)."""
    w = b.words
    radius = w["@"][0] if "@" in w else math.hypot(y, x)
    theta = _radians(w["^"][0]) if "^" in w else math.atan2(y, x)
    return _point(radius, theta)


def _radians(degrees: float) -> float:
    return degrees * math.pi / 180.0  # rs274ngc's D2R


def _point(radius: float, theta: float) -> tuple[float, float]:
    return radius * math.cos(theta), radius * math.sin(theta)
