"""Figure (a): programmed geometry and planned path in XY, with zooms on the worst corners.

Each zoom draws the tolerance band as the programmed path stroked 2 x tolerance wide with
round caps and joins: exactly the set of points within the tolerance of the path.
"""

from __future__ import annotations

import numpy as np

from gcodetraj.plot.deviation import deviations, worst_corners

ZOOMS = 3


def _polyline(seg, spacing: float) -> np.ndarray:
    n = 2 if seg.kind in ("line", "rapid") else int(np.clip(seg.length / spacing, 16, 20000))
    return seg.via_points(n)


def path_figure(program, table, tolerance, title: str):
    """The figure; ``tolerance(segment)`` gives each segment's tolerance in mm."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(12, 7.5), dpi=100)
    ax = fig.add_axes([0.06, 0.08, 0.58, 0.82])
    p = table.p
    span = float(np.ptp(p[:, :2], axis=0).max()) or 1.0
    dist, tol = deviations(program, table, tolerance)
    for i, seg in enumerate(program.segments):
        xy = _polyline(seg, span / 4000)
        rapid = seg.kind == "rapid"
        ax.plot(xy[:, 0], xy[:, 1], color="0.55" if rapid else "black", lw=0.9, ls="--" if rapid else "-",
                label=("programmed rapid (G0)" if rapid else "programmed path") if i < 2 else None, zorder=2)
    ax.plot(p[:, 0], p[:, 1], color="tab:blue", lw=1.2, label="planned path", zorder=3)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    ax.set_title(title, loc="left", fontsize=11)
    ax.grid(True, lw=0.3)
    handles, labels = ax.get_legend_handles_labels()
    seen = dict(zip(labels, handles))
    rows = worst_corners(p[:, :2], table.line, dist, ZOOMS, spacing=max(10 * float(tol.max()), span / 20))
    zooms = []
    for k, row in enumerate(rows):
        inset = ax.inset_axes([1.1, 1.0 - (k + 1) * 0.345 + 0.05, 0.5, 0.26])
        zooms.append((inset, row))
    fig.canvas.draw()  # lay out, so that a millimetre's size in points is known
    band = None
    for k, (inset, row) in enumerate(zooms):
        band = _zoom(inset, program, table, tolerance, row, dist[row], tol[row], span, k + 1)
        ax.indicate_inset_zoom(inset, edgecolor="tab:red", alpha=0.8)
        ax.annotate(str(k + 1), p[row, :2], xytext=(4, 4), textcoords="offset points", color="tab:red",
                    fontsize=9, zorder=5)
    if band is not None:
        from matplotlib.patches import Patch

        seen["tolerance band (zooms)"] = Patch(color="tab:orange", alpha=0.25)
    ax.legend(seen.values(), seen.keys(), loc="best", fontsize=8)
    return fig


def _zoom(inset, program, table, tolerance, row, dev, tol, span, number):
    half = 4.0 * max(tol, dev)
    cx, cy = table.p[row, :2]
    inset.set_xlim(cx - half, cx + half)
    inset.set_ylim(cy - half, cy + half)
    inset.set_aspect("equal", adjustable="box")
    inset.apply_aspect()
    box = inset.get_position()  # figure fraction, after the aspect is applied
    fig = inset.figure
    points_per_mm = box.width * fig.get_figwidth() * 72.0 / (2 * half)
    band = None
    for seg in program.segments:
        xy = _polyline(seg, min(span / 4000, half / 200))
        lo, hi = xy[:, :2].min(axis=0), xy[:, :2].max(axis=0)
        if np.any(lo > [cx + 2 * half, cy + 2 * half]) or np.any(hi < [cx - 2 * half, cy - 2 * half]):
            continue
        width = 2 * float(tolerance(seg)) * points_per_mm
        (band,) = inset.plot(xy[:, 0], xy[:, 1], color="tab:orange", alpha=0.25, lw=width,
                             solid_capstyle="round", solid_joinstyle="round", zorder=1)
        inset.plot(xy[:, 0], xy[:, 1], color="black", lw=0.8, zorder=2)
    inset.plot(table.p[:, 0], table.p[:, 1], color="tab:blue", lw=1.2, zorder=3)
    inset.plot([cx], [cy], "o", color="tab:red", ms=3, zorder=4)
    inset.set_title(f"{number}: deviation {dev * 1e3:.1f} µm, tolerance {tol * 1e3:.0f} µm "
                    f"(line {int(table.line[row])})", fontsize=8)
    inset.tick_params(labelsize=7)
    inset.set_xlabel("x [mm]", fontsize=7, labelpad=1)
    inset.set_ylabel("y [mm]", fontsize=7, labelpad=1)
    return band
