"""Our reconstruction of the thesis's butterfly (ch. 4.5.3): Fay's butterfly curve,
x = sin t (e^cos t - 2 cos 4t - sin^5((2t - pi)/24)), y = cos t (same factor), over one turn
t in [0, 2 pi], scaled by 10 mm per unit (58 x 49 mm, 356 mm of path), least-squares
fitted by a clamped degree-5 (order 6) B-spline with 101 control points on uniform knots and
emitted as ONE G5.2 L6 block (LinuxCNC-style: the block's knots are clamped and uniform, as
gcodetraj/gcode/splines.py builds them), translated so that it starts at the origin. The fit
is within 5e-7 mm of the curve at 4001 samples. One turn at this scale gives motion times in
the thesis's range at its limits (v 80, a 1000, j 20000: grid method 4.4 s against its 4.44 s).
The thesis's geometry is not published exactly; compare trends and ratios, not absolute times.

    python bench/butterfly_sample.py > butterfly.ngc
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

SCALE = 10.0  # mm per unit of Fay's curve
CONTROL_POINTS = 101
DEGREE = 5
SAMPLES = 4001


def fay(t: np.ndarray) -> np.ndarray:
    r = np.exp(np.cos(t)) - 2.0 * np.cos(4.0 * t) - np.sin((2.0 * t - math.pi) / 24.0) ** 5
    return np.stack([np.sin(t) * r, np.cos(t) * r], axis=1)


def butterfly_control_points(scale: float = SCALE, n_ctrl: int = CONTROL_POINTS, degree: int = DEGREE) -> np.ndarray:
    """(n_ctrl, 2) control points in mm, first one at the origin (the program start)."""
    from scipy.interpolate import make_lsq_spline

    from gcodetraj.spline.bspline import clamped_knots

    u = np.linspace(0.0, 1.0, SAMPLES)
    pts = fay(2.0 * math.pi * u) * scale
    spl = make_lsq_spline(u, pts, np.asarray(clamped_knots(degree, n_ctrl)), k=degree)
    ctrl = np.asarray(spl.c)
    return ctrl - ctrl[0]


def butterfly_gcode(feed_mm_min: float = 6000.0) -> str:
    ctrl = butterfly_control_points()
    lines = ["(Fay's butterfly, one turn: one G5.2 order-6 B-spline block, 101 control points)",
             "G21 G17 G90", "G0 X0.000000 Y0.000000", f"F{feed_mm_min:g}", f"G5.2 P1 L{DEGREE + 1}"]
    for x, y in ctrl[1:]:
        lines.append(f"     X{x:.6f} Y{y:.6f} P1")
    lines += ["G5.3", "M2", ""]
    return "\n".join(lines)


if __name__ == "__main__":
    print(butterfly_gcode(), end="")
