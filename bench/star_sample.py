"""Our reconstruction of the thesis's star (ch. 4.5.2): a C2 five-pointed star-like curve as one
G5.2 cubic NURBS block. The thesis's geometry is not published exactly; compare trends."""

from __future__ import annotations

import math


def star_gcode(outer: float = 25.0, inner: float = 10.0, points: int = 5, feed_mm_min: float = 6000.0) -> str:
    """Closed cubic B-spline (clamped, uniform knots) through a star polygon's vertices,
    starting and ending at the first outer vertex (repeated control points at the ends)."""
    verts = []
    for i in range(2 * points):
        r = outer if i % 2 == 0 else inner
        t = math.pi / 2 + math.pi * i / points
        verts.append((r * math.cos(t), r * math.sin(t)))
    verts.append(verts[0])
    x0, y0 = verts[0]
    verts = [(x - x0, y - y0) for x, y in verts]  # start at the program start: no lead-in move
    x0, y0 = 0.0, 0.0
    lines = ["(star-like C2 curve: one G5.2 cubic NURBS block)", "G21 G17 G90",
             f"G0 X{x0:.6f} Y{y0:.6f}", f"F{feed_mm_min:g}", "G5.2 P1 L4"]
    for x, y in verts[1:]:
        lines.append(f"     X{x:.6f} Y{y:.6f} P1")
    lines += ["G5.3", "M2", ""]
    return "\n".join(lines)


if __name__ == "__main__":
    print(star_gcode(), end="")
