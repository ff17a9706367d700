"""Our reconstructions of the thesis's chapter-3 paths as G1 chains of via-points, for `gcodetraj pareto`.

    python bench/pareto_samples.py      # (re)writes samples/sshape.ngc and samples/gemini.ngc

S-shape (thesis Fig. 3.4, coordinates not published): nine via-points on two semicircles of
radius 30 mm (x-y plane, 60 x 120 mm), the lower one bulging to +x, the upper one to -x, from
(0, 0) to (0, 120). GEMINI (ch. 3.5.3): the 79 points of the UIUC file gemini.dat (upper
surface from the trailing edge to the leading edge, then the lower surface back), chord scaled
to 100 mm and shifted so that the first point is the program start (0, 0). The corpus is read
from $GCODETRAJ_CORPUS, else ../shared/corpus beside the repository.
Both use F 12000 mm/min (200 mm/s): above what the axis limits allow, as the thesis has no feed.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
FEED = 12000.0  # mm/min


def _chain(title: str, points, feed: float = FEED) -> str:
    """G1 moves through ``points`` (x, y); the first must be the start point (0, 0)."""
    assert points[0] == (0.0, 0.0)
    lines = [f"({title})", "(first via-point = program start 0,0,0: no lead-in move)", "G21 G17 G90", f"F{feed:g}"]
    lines += [f"G1 X{x:.6f} Y{y:.6f}" for x, y in points[1:]]
    return "\n".join(lines + ["M2", ""])


def sshape_gcode(radius: float = 30.0) -> str:
    lower = [(radius * math.cos(a), radius + radius * math.sin(a)) for a in map(math.radians, (-90, -45, 0, 45, 90))]
    upper = [(radius * math.cos(a), 3 * radius + radius * math.sin(a)) for a in map(math.radians, (-135, 180, 135, 90))]
    pts = [(round(x, 9) + 0.0, round(y, 9) + 0.0) for x, y in lower + upper]
    return _chain("S-shape: 9 via-points on two R30 semicircles, our reconstruction of thesis Fig. 3.4", pts)


def corpus_dir() -> Path:
    return Path(os.environ.get("GCODETRAJ_CORPUS") or REPO.parent / "shared" / "corpus")


def gemini_gcode(chord: float = 100.0) -> str:
    rows = (corpus_dir() / "airfoils" / "gemini.dat").read_text().splitlines()[1:]
    pts = [tuple(chord * float(v) for v in r.split()) for r in rows if r.strip()]
    x0, y0 = pts[0]
    pts = [(round(x - x0, 9) + 0.0, round(y - y0, 9) + 0.0) for x, y in pts]
    return _chain(f"GEMINI airfoil: UIUC gemini.dat, {len(pts)} points, chord {chord:g} mm, "
                  "trailing edge at the start", pts)


if __name__ == "__main__":
    for name, text in (("sshape.ngc", sshape_gcode()), ("gemini.ngc", gemini_gcode())):
        (REPO / "samples" / name).write_text(text)
        print(REPO / "samples" / name)
