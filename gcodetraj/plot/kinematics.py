"""Figure (b): per-axis velocity, acceleration and jerk against time with the limits, and the
path speed against the programmed feed."""

from __future__ import annotations

import numpy as np

AXES = ("x", "y", "z")
COLORS = ("tab:blue", "tab:orange", "tab:green")


def _feed_per_row(program, table) -> np.ndarray:
    """Programmed feed (mm/s) of each row's line; NaN for rapids and lines without motion."""
    feed: dict[int, float] = {}
    for seg in program.segments:
        feed[seg.line] = max(feed.get(seg.line, 0.0), float(seg.feed))
    out = np.array([feed.get(int(line), np.nan) for line in table.line])
    out[~np.isfinite(out)] = np.nan
    return out


def kinematics_figure(program, table, limits, title: str):
    """``limits``: vmax, amax, jmax arrays (3,) in mm/s, mm/s^2, mm/s^3."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(12, 10), dpi=100)
    axs = fig.subplots(4, 1, sharex=True)
    rows = (("v", table.v, limits.vmax, "velocity [mm/s]"), ("a", table.a, limits.amax, "acceleration [mm/s²]"),
            ("j", table.j, limits.jmax, "jerk [mm/s³]"))
    for ax, (name, values, lim, label) in zip(axs, rows):
        moving = [k for k in range(3) if np.any(values[:, k] != 0)] or [0]
        for k in moving:
            ax.plot(table.t, values[:, k], color=COLORS[k], lw=0.8, label=f"{name}{AXES[k]}")
        for k in moving:
            if k == moving[0] or lim[k] != lim[moving[0]]:
                tag = f"±limit {AXES[k]}" if len(set(np.asarray(lim)[moving])) > 1 else "±limit"
                ax.axhline(lim[k], color=COLORS[k] if tag != "±limit" else "tab:red", ls="--", lw=1, label=tag)
                ax.axhline(-lim[k], color=COLORS[k] if tag != "±limit" else "tab:red", ls="--", lw=1)
        ax.set_ylabel(label)
        ax.grid(True, lw=0.3)
        ax.legend(loc="upper right", fontsize=8, ncol=4)
    speed = np.linalg.norm(table.v, axis=1)
    ax = axs[3]
    ax.plot(table.t, speed, color="tab:blue", lw=0.9, label="path speed |v|")
    ax.plot(table.t, _feed_per_row(program, table), color="black", ls="--", lw=1, label="programmed feed F")
    ax.set_ylabel("speed [mm/s]")
    ax.set_xlabel("time [s]")
    ax.grid(True, lw=0.3)
    ax.legend(loc="upper right", fontsize=8)
    axs[0].set_title(title, loc="left", fontsize=11)
    fig.align_ylabels(axs)
    fig.subplots_adjust(left=0.08, right=0.98, top=0.95, bottom=0.06, hspace=0.12)
    return fig
