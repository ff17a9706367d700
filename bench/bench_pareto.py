"""`gcodetraj pareto` on our reconstructions of the thesis's chapter-3 studies.

    python bench/bench_pareto.py [sshape|gemini|trident ...]

sshape (ch. 3.5.2, 3.5.4): samples/sshape.ngc, 9 via-points interpolated by a degree-5 B-spline,
v 80, a 500, j 20000, t_max 6 s; the B-spline u(t) (16 control points) and the linear baseline
u = lambda t. gemini (ch. 3.5.3): samples/gemini.ngc, 79 via-points approximated with 12 control
points, v 150, a 1000, j 30000, t_max 8 s. trident: tests/fixtures/pareto_trident.ngc (one G5.2
block, default limits), no thesis figure. The samples are written by bench/pareto_samples.py.

Per run: the command line, the front (omega, t_f, J), the knee, the wall time of the command,
and the worst |v|, |a|, |j| over the axes as ratios to the limits from a dense evaluation of the
knee's motion (DENSE points, not the 1 ms table), with the thesis's figures beside.

What is comparable: the thesis does not publish its S-shape coordinates, and our GEMINI fit
differs from its fit (its total squared error is [123.34, 8.17] mm^2, ours is printed), so
absolute times are not. The knee's omega, its position on the front (t_f / t_max), the shape of
the front and the ranking of B-spline against linear u(t) are. Our limits are guaranteed by
hull bounds (conservative: the dense ratios stay below 1), the thesis's by sampled maxima of
the path derivatives. Our linear baseline refits the via-points with s' = s'' = 0 at both ends
as the thesis describes, so its curve is another curve (its deviation is printed).
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from gcodetraj.gcode.load import load_program  # noqa: E402
from gcodetraj.geometry.spline import Spline  # noqa: E402
from gcodetraj.plan.pareto import ReparamPiece  # noqa: E402

DENSE = 200_001
# study: (program, limits v a j, t_max, [(label, extra flags)], thesis text). The G1 chains are the
# thesis's via-points, the design intent: the tables follow the fitted curve (--path fit).
STUDIES = {
    "sshape": ("samples/sshape.ngc", (80, 500, 20000), 6.0,
               [("bspline", ["--path", "fit"]), ("linear", ["--reparam", "linear", "--path", "fit"])],
               "thesis: knee t_f 3.63 s at omega* 0.51 (60% of t_max); linear knee ~3% slower, J of the B-spline "
               "knee ~75% below the linear one's"),
    "gemini": ("samples/gemini.ngc", (150, 1000, 30000), 8.0,
               [("bspline", ["--fit", "approximate", "--fit-points", "12", "--path", "fit"])],
               "thesis: knee t_f 4.52 s at omega* 0.52; fit total squared error [123.34, 8.17] mm^2"),
    "trident": ("tests/fixtures/pareto_trident.ngc", (80, 500, 10000), None, [("bspline", [])], "no thesis figure"),
}


def _dense_ratios(report: dict, program_path: str, limits) -> np.ndarray:
    """Worst |v|, |a|, |j| / limit over all axes along the chosen point, DENSE evaluations."""
    fit = report["fit"]
    if fit:
        seg = Spline(fit["control_points"], fit["degree"], 0, np.inf, None, fit["knots"])
    else:
        seg = load_program(str(REPO / program_path)).segments[0]
    chosen = report["chosen"]
    piece = ReparamPiece(seg, np.array(chosen["ctrl"]), chosen["t_f"])
    _, v, a, j = piece.evaluate(np.linspace(0.0, chosen["t_f"], DENSE))
    return np.array([np.abs(x).max() / lim for x, lim in zip((v, a, j), limits)])


def run(name: str) -> None:
    program, (v, a, j), t_max, cases, thesis = STUDIES[name]
    print(f"== {name}: {program}, v {v}, a {a}, j {j}" + (f", t_max {t_max:g} s" if t_max else ""))
    knees = {}
    with tempfile.TemporaryDirectory() as tmp:
        for label, flags in cases:
            out = Path(tmp) / label
            cmd = ["gcodetraj", "pareto", program, "--vmax", str(v), "--amax", str(a), "--jmax", str(j),
                   *(["--tmax", f"{t_max:g}"] if t_max else []), *flags,
                   "-o", f"{out}-knee.csv", "--front", f"{out}-front.csv", "--report", f"{out}.json"]
            print("$ " + " ".join(cmd).replace(tmp + "/", ""))
            t0 = time.perf_counter()
            res = subprocess.run([sys.executable, "-m", "gcodetraj", *cmd[1:]], cwd=REPO, capture_output=True, text=True)
            wall = time.perf_counter() - t0
            if res.returncode:
                print(res.stderr)
                continue
            rep = json.loads(Path(f"{out}.json").read_text())
            if rep["fit"]:
                f = rep["fit"]
                print(f"  fit: {f['method']}, {f['via_points']} via-points, {f['n_ctrl']} control points, max deviation "
                      f"from the G1 polyline {f['max_deviation_mm']:.3f} mm, squared residuals "
                      f"[{f['sum_sq_residual_mm2'][0]:.2f}, {f['sum_sq_residual_mm2'][1]:.2f}] mm^2")
            print(f"  front ({len(rep['points'])} points)   omega      t_f s        J mm^2/s^5")
            for q in rep["points"]:
                mark = "  <- knee" if q["omega"] == rep["knee"]["omega"] else ""
                print(f"  {'':22}{q['omega']:7.4f} {q['t_f']:10.4f} {q['jerk_integral']:16.6g}{mark}")
            k = rep["knee"]
            ratios = _dense_ratios(rep, program, (v, a, j))
            print(f"  knee: omega {k['omega']:.4f}, t_f {k['t_f']:.4f} s ({k['t_f'] / rep['t_max_s']:.0%} of t_max), "
                  f"J {k['jerk_integral']:.6g}; command {wall:.1f} s wall, {rep['solver']['nlp_solves']} NLP solves; "
                  f"dense worst ratio v {ratios[0]:.3f} a {ratios[1]:.3f} j {ratios[2]:.3f}; "
                  f"verify {'ok' if all(c['ok'] for c in rep['verify'].values()) else 'FAILED'}")
            knees[label] = k
    if len(knees) == 2:
        b, lin = knees["bspline"], knees["linear"]
        print(f"  linear knee / B-spline knee: t_f {lin['t_f'] / b['t_f'] - 1:+.1%}, "
              f"J {lin['jerk_integral'] / b['jerk_integral'] - 1:+.1%} "
              f"(B-spline J {1 - b['jerk_integral'] / lin['jerk_integral']:.1%} below linear)")
    print(f"  {thesis}")


if __name__ == "__main__":
    for study in sys.argv[1:] or list(STUDIES):
        run(study)
