"""The Pareto front figure of `gcodetraj pareto --plot DIR`: t_f against J, knee marked.

Entry call: front_figure (read_front reads a baseline front CSV to draw beside it).
matplotlib is imported here only, when a plot is asked for.
"""

from __future__ import annotations

import os

import numpy as np

from gcodetraj.errors import GcodetrajError, SourceSpot

HEADER = "omega,t_f,jerk_integral"


def read_front(path: str) -> np.ndarray:
    """(rows, 3) of a front CSV written by `gcodetraj pareto`; a clean error otherwise."""
    try:
        with open(path, encoding="utf-8") as f:
            lines = f.read().splitlines()
    except (OSError, UnicodeDecodeError) as e:
        raise GcodetrajError(f"cannot read the front: {getattr(e, 'strerror', None) or e}", SourceSpot(path)) from None
    if not lines or lines[0] != HEADER:
        raise GcodetrajError(f"not a front CSV: the first line must be '{HEADER}'",
                             SourceSpot(path, 1, 1, lines[0] if lines else ""))
    rows = []
    for i, text in enumerate(lines[1:], start=2):
        try:
            row = [float(v) for v in text.split(",")]
        except ValueError:
            row = []
        if len(row) != 3 or not np.all(np.isfinite(row)):
            raise GcodetrajError("expected three numbers: omega,t_f,jerk_integral", SourceSpot(path, i, 1, text))
        rows.append(row)
    if not rows:
        raise GcodetrajError("the front has no points", SourceSpot(path, 1))
    return np.array(rows)


def _import_pyplot():
    try:
        import matplotlib
    except ImportError:
        raise GcodetrajError("--plot needs matplotlib: pip install 'gcodetraj[plot]'") from None
    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def front_figure(result, name: str, baseline: np.ndarray | None = None, baseline_path: str | None = None):
    """The front of ``result`` (a ParetoResult), its knee and chosen point, and a baseline front if given."""
    plt = _import_pyplot()
    fig, ax = plt.subplots(figsize=(6.4, 4.4), layout="constrained")
    t = np.array([q.t_f for q in result.points])
    J = np.array([q.jerk_integral for q in result.points])
    label = "u(t) linear" if result.stats["reparam"] == "linear" else "u(t) B-spline"
    ax.plot(t, J, "o-", color="tab:blue", ms=4, label=f"{label} ({len(t)} points)")
    k = result.knee
    ax.plot([k.t_f], [k.jerk_integral], "*", color="tab:red", ms=14,
            label=f"knee: t_f {k.t_f:.3f} s, omega {k.omega:.3g}")
    if result.chosen is not result.knee:
        c = result.chosen
        ax.plot([c.t_f], [c.jerk_integral], "s", color="tab:green", ms=8, label=f"chosen omega {c.omega:.3g}")
    if baseline is not None:
        ax.plot(baseline[:, 1], baseline[:, 2], "^--", color="tab:gray", ms=4,
                label=f"{os.path.basename(baseline_path)} ({len(baseline)} points)")
        # its knee: the anchors are its extremes (t_f from min to t_max, J from max to min)
        t_b, J_b = baseline[:, 1], baseline[:, 2]
        norm = np.hypot((t_b - t_b.min()) / np.ptp(t_b), (J_b - J_b.min()) / np.ptp(J_b)) if len(t_b) > 1 else [0]
        i = int(np.argmin(norm))
        ax.plot([t_b[i]], [J_b[i]], "*", color="tab:gray", ms=12, label=f"its knee: t_f {t_b[i]:.3f} s")
    ax.set_yscale("log")
    ax.set_xlabel("motion time t_f [s]")
    ax.set_ylabel("jerk integral J [mm^2/s^5]")
    ax.set_title(f"{name} — time-jerk Pareto front")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    return fig
