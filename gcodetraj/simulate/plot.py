"""The figures of `gcodetraj simulate --plot DIR` (matplotlib, imported only here).

TABLESTEM-tracking.FMT: the programmed path, the setpoints and the tool's actual path in XY,
with zooms on the three rows of largest contour error (different lines); TABLESTEM-following.FMT:
the following error per axis and the contour error against time.
"""

from __future__ import annotations

import os

import numpy as np

from gcodetraj.errors import GcodetrajError
from gcodetraj.plot.deviation import worst_corners

AXES = ("x", "y", "z")
COLORS = ("tab:blue", "tab:orange", "tab:green")
ZOOMS = 3


def simulation_figures(run, outdir: str, fmt: str = "png") -> list[str]:
    """Draw and write both figures; returns the files written."""
    try:
        import matplotlib
    except ImportError:
        raise GcodetrajError("--plot needs matplotlib: pip install 'gcodetraj[plot]'") from None
    matplotlib.use("Agg", force=True)
    from gcodetraj.plot.save import save_figures

    title = f"{run.report['source']} ({run.report['setpoints']}, mode {run.report['mode']})"
    figures = {"tracking": _tracking(run, run.geometry, title), "following": _following(run, title)}
    return save_figures(figures, outdir, os.path.splitext(run.report["setpoints"])[0], fmt)


def _geometry_xy(geometry, spacing: float) -> list[np.ndarray]:
    out = []
    for seg in geometry.segments:
        n = 2 if seg.kind in ("line", "rapid") else int(np.clip(seg.length / spacing, 16, 20000))
        out.append(seg.via_points(n)[:, :2])
    return out


def _tracking(run, geometry, title: str):
    from matplotlib.figure import Figure

    cols = run.columns
    actual, setpoint, contour, lines = cols[:, 1:3], cols[:, 1:3] + cols[:, 4:6], cols[:, 7], cols[:, 8]
    fig = Figure(figsize=(12, 7.5), dpi=100)
    ax = fig.add_axes([0.06, 0.08, 0.58, 0.82])
    span = float(np.ptp(setpoint, axis=0).max()) or 1.0
    paths = _geometry_xy(geometry, span / 4000)
    for i, xy in enumerate(paths):
        ax.plot(xy[:, 0], xy[:, 1], color="black", lw=0.8, label="programmed path" if i == 0 else None)
    ax.plot(setpoint[:, 0], setpoint[:, 1], color="tab:blue", lw=1.0, label="setpoints (table)")
    ax.plot(actual[:, 0], actual[:, 1], color="tab:red", lw=1.0, ls="--", label="actual (simulated)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    ax.set_title(title, loc="left", fontsize=11)
    ax.grid(True, lw=0.3)
    ax.legend(loc="best", fontsize=8)
    rows = worst_corners(actual, lines, contour, ZOOMS, spacing=span / 20)
    for k, row in enumerate(rows):
        inset = ax.inset_axes([1.1, 1.0 - (k + 1) * 0.345 + 0.05, 0.5, 0.26])
        gap = float(np.linalg.norm(setpoint[row] - actual[row]))
        half = max(1.5 * contour[row], 4.0 * gap, 1e-3)
        cx, cy = actual[row]
        for xy in paths:
            inset.plot(xy[:, 0], xy[:, 1], color="black", lw=0.8)
        inset.plot(setpoint[:, 0], setpoint[:, 1], color="tab:blue", lw=1.0)
        inset.plot(actual[:, 0], actual[:, 1], color="tab:red", lw=1.0, ls="--")
        inset.plot([cx], [cy], "o", color="tab:red", ms=3)
        inset.set_xlim(cx - half, cx + half)
        inset.set_ylim(cy - half, cy + half)
        inset.set_aspect("equal", adjustable="box")
        inset.set_title(f"{k + 1}: contour error {contour[row] * 1e3:.1f} µm at t {cols[row, 0]:.3f} s "
                        f"(line {int(lines[row])})", fontsize=8)
        inset.tick_params(labelsize=7)
        ax.indicate_inset_zoom(inset, edgecolor="tab:red", alpha=0.8)
        ax.annotate(str(k + 1), (cx, cy), xytext=(4, 4), textcoords="offset points", color="tab:red", fontsize=9)
    return fig


def _following(run, title: str):
    from matplotlib.figure import Figure

    res = run.response
    fig = Figure(figsize=(12, 7), dpi=100)
    top, bottom = fig.subplots(2, 1, sharex=True)
    err = res.error * 1e3
    for k, name in enumerate(AXES):
        if np.any(err[:, k]):
            stats = run.report["following_error"][name]
            top.plot(res.t, err[:, k], color=COLORS[k], lw=0.7,
                     label=f"e{name}: mean |e| {stats['mean_abs_mm'] * 1e3:.2f} µm, max {stats['max_abs_mm'] * 1e3:.2f} µm")
    top.set_ylabel("following error [µm]")
    top.grid(True, lw=0.3)
    top.legend(loc="upper right", fontsize=8)
    top.set_title(title, loc="left", fontsize=11)
    cols = run.columns
    bottom.plot(cols[:, 0], cols[:, 7] * 1e3, color="tab:red", lw=0.8, label="actual tool")
    bottom.plot(cols[:, 0], run.setpoint_contour * 1e3, color="tab:blue", lw=0.8, ls="--", label="setpoints")
    bottom.set_ylabel("contour error [µm]")
    bottom.set_xlabel("time [s]")
    bottom.grid(True, lw=0.3)
    bottom.legend(loc="upper right", fontsize=8)
    fig.align_ylabels([top, bottom])
    fig.subplots_adjust(left=0.08, right=0.98, top=0.94, bottom=0.08, hspace=0.1)
    return fig
