"""Arc centres from IJK or R words, with LinuxCNC's tolerances and messages (interp_arc.cc).

Everything here is in the plane's (first, second) coordinates, in program units and in the
current coordinate system, as rs274ngc computes it, so the tolerance tests and the numbers
in the messages match LinuxCNC's.
"""

from __future__ import annotations

import math

from gcodetraj.gcode.modal import BlockError

PLANE_LETTERS = {"G17": ("X", "Y"), "G18": ("Z", "X"), "G19": ("Y", "Z")}

# interp_internal.hh; "inch" selects the imperial value
RADIUS_TOLERANCE = {True: 0.00005, False: 0.00005 * 25.4}  # smallest radius; R-arc slack
CENTER_ARC_RADIUS_TOLERANCE = {True: 2 * 0.001 * math.sqrt(2), False: 2 * 0.01 * math.sqrt(2)}
SPIRAL_RELATIVE_TOLERANCE = 0.001
TINY = 1e-12


def _where(plane: str, start, center, end) -> str:
    a, b = PLANE_LETTERS[plane]
    return (f"start=({a}{start[0]:.4f},{b}{start[1]:.4f}) "
            f"center=({a}{center[0]:.4f},{b}{center[1]:.4f}) "
            f"end=({a}{end[0]:.4f},{b}{end[1]:.4f})")


def ijk_center(plane: str, start, end, offset, absolute: bool, inch: bool, col: int):
    """Centre of a centre-format arc; rejects radii that differ beyond LinuxCNC's rule.

    The rule (tests/interp/bad/README.arc-radius-tolerance): with t_abs = 2 sqrt(2) x 0.001
    inch (0.01 mm) and t_rel = 0.1 %, the arc fails if the radius error exceeds 100 t_abs,
    or if it exceeds t_abs while its relative error exceeds t_rel.
    """
    if absolute:
        center = (offset[0], offset[1])
    else:
        center = (start[0] + offset[0], start[1] + offset[1])
    r1 = math.hypot(center[0] - start[0], center[1] - start[1])
    r2 = math.hypot(center[0] - end[0], center[1] - end[1])
    if r1 < RADIUS_TOLERANCE[inch] or r2 < RADIUS_TOLERANCE[inch]:
        raise BlockError(f"Zero-radius arc: {_where(plane, start, center, end)} "
                         f"r1={r1:.4f} r2={r2:.4f}", col)
    abs_err = abs(r1 - r2)
    rel_err = abs_err / max(r1, r2)
    t_abs = CENTER_ARC_RADIUS_TOLERANCE[inch]
    if abs_err > 100.0 * t_abs or (abs_err > t_abs and rel_err > SPIRAL_RELATIVE_TOLERANCE):
        raise BlockError(
            "Radius to end of arc differs from radius to start: "
            f"{_where(plane, start, center, end)} r1={r1:.4f} r2={r2:.4f} "
            f"abs_err={abs_err:.4g} rel_err={rel_err * 100:.4f}%", col)
    return center


def r_center(start, end, radius: float, clockwise: bool, inch: bool, col: int):
    """Centre of a radius-format arc; a negative R takes the long way (more than half a turn)."""
    if end[0] == start[0] and end[1] == start[1]:
        raise BlockError("Current point same as end point of arc", col)
    abs_radius = abs(radius)
    mid = (0.5 * (end[0] + start[0]), 0.5 * (end[1] + start[1]))
    half_length = math.hypot(mid[0] - end[0], mid[1] - end[1])
    if half_length - abs_radius > RADIUS_TOLERANCE[inch]:
        raise BlockError("Arc radius too small to reach end point", col)
    if half_length / abs_radius > 1.0 - TINY:
        half_length = abs_radius  # a small error is allowed for a semicircle
    chord_angle = math.atan2(end[1] - start[1], end[0] - start[0])
    right_of_chord = clockwise == (radius > 0)
    theta = chord_angle - 0.5 * math.pi if right_of_chord else chord_angle + 0.5 * math.pi
    offset = abs_radius * math.cos(math.asin(half_length / abs_radius))
    return (mid[0] + offset * math.cos(theta), mid[1] + offset * math.sin(theta))
