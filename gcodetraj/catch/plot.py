"""Figures of a catch (`gcodetraj plot SPEC.toml TABLE`): STEM-joints.FMT and STEM-arm.FMT.

(a) joints: q, q', q'' of the three joints against time, with the velocity and acceleration
limits (and the joint ranges, if the spec has them) and the catch time marked.
(b) arm: the arm drawn at a few instants (start, catch, during the deceleration, end) in the
workspace box, with the end-effector path, the catch point and the object's velocity.

Entry call: render_catch_plots. matplotlib is imported inside it (the caller selects Agg).
"""

from __future__ import annotations

import os

import numpy as np

from gcodetraj.errors import GcodetrajError, SourceSpot
from gcodetraj.numerics import CHECK_SLACK

COLORS = ("tab:blue", "tab:orange", "tab:green")
DECEL_FRACTIONS = (0.25, 0.5, 0.75)  # arm poses drawn during the deceleration, as fractions of t_d
FK_TOLERANCE_M = 1e-6  # the table's x, y against the spec's links: a larger gap means another arm


def render_catch_plots(spec_path: str, table_path: str, outdir: str | None, fmt: str) -> list[str]:
    """Draw (a) joint profiles and (b) arm poses of a joint table planned from the catch spec; returns the files."""

    from gcodetraj.catch.spec import load_catch_spec
    from gcodetraj.catch.table import read_joints_csv
    from gcodetraj.emit.sample import TableFormatError

    spec = load_catch_spec(spec_path)
    try:
        table = read_joints_csv(table_path)
    except TableFormatError as e:
        if e.message.startswith("not a "):  # a setpoint table, or anything else, given with a catch spec
            raise TableFormatError(f"{e.message}: a catch spec is plotted with the joint table `gcodetraj catch` "
                                   "wrote from it", e.spot) from None
        raise
    _check_match(spec, table, spec_path, table_path)
    t_c, t_d = table.meta["catch_time_s"], table.meta["decel_time_s"]
    force = spec.object.mass * float(np.hypot(*spec.catch.velocity)) / t_d if t_d > 0 else float("inf")
    title = (f"{os.path.basename(spec_path)} — catch t_c = {t_c:g} s, deceleration t_d = {t_d:.4g} s, "
             f"impact force {force:.3g} N")
    outdir = outdir or os.path.dirname(os.path.abspath(table_path))
    stem = os.path.splitext(os.path.basename(table_path))[0]
    figures = {"joints": joints_figure(spec, table, t_c, title), "arm": arm_figure(spec, table, t_c, t_d, title)}
    from gcodetraj.plot.save import save_figures

    return save_figures(figures, outdir, stem, fmt)


def _check_match(spec, table, spec_path, table_path) -> None:
    """The table must come from this spec: same catch time, and its x, y the spec arm's FK of q."""
    from gcodetraj.catch import kinematics

    where = SourceSpot(str(table_path))
    if len(table) < 2:
        raise GcodetrajError("nothing to plot: the joint table has fewer than two rows", where)
    if np.any(np.diff(table.t) <= 0):
        raise GcodetrajError("the joint table's times do not increase", where)
    t_c, t_d = table.meta["catch_time_s"], table.meta["decel_time_s"]
    if not (t_c > 0 and t_d > 0):
        raise GcodetrajError(f"the header's catch_time_s = {t_c:g} s and decel_time_s = {t_d:g} s must be positive",
                             where)
    if abs(t_c - spec.catch.time) > CHECK_SLACK * max(1.0, spec.catch.time):
        raise GcodetrajError(f"the table was not planned from {spec_path}: its catch time is {t_c:g} s, "
                             f"the spec's {spec.catch.time:g} s", where)
    gap = float(np.max(np.hypot(*(kinematics.fk(spec.arm.links, table.q) - table.p).T)))
    if gap > FK_TOLERANCE_M:
        raise GcodetrajError(f"the table was not planned from {spec_path}: its x, y differ by up to {gap:.3g} m "
                             f"from the spec arm (links {list(spec.arm.links)} m) at its joint angles", where)


def joints_figure(spec, table, t_c: float, title: str):
    """q, q', q'' against time, three joints, limits dashed in each joint's colour, the catch marked."""
    from matplotlib.figure import Figure

    arm = spec.arm
    fig = Figure(figsize=(12, 9), dpi=100)
    axs = fig.subplots(3, 1, sharex=True)
    rows = ((table.q, "q", "angle [rad]", (arm.q_min, arm.q_max), "range"),
            (table.dq, "q̇", "velocity [rad/s]", (arm.vmax, None), "±vmax"),
            (table.ddq, "q̈", "acceleration [rad/s²]", (arm.amax, None), "±amax"))
    for ax, (values, sym, label, (lim, upper), tag) in zip(axs, rows):
        for j in range(3):
            ax.plot(table.t, values[:, j], color=COLORS[j], lw=1.2, label=f"{sym}{j + 1}")
        if lim is not None:
            for j in range(3):
                lo, hi = (lim[j], upper[j]) if upper is not None else (-lim[j], lim[j])
                ax.axhline(hi, color=COLORS[j], ls="--", lw=0.9, alpha=0.8, label=f"{tag} {j + 1}")
                ax.axhline(lo, color=COLORS[j], ls="--", lw=0.9, alpha=0.8)
        ax.axvline(t_c, color="black", ls=":", lw=1.2, label="catch t_c")
        ax.axvspan(t_c, table.t[-1], color="0.92", zorder=0, label="deceleration" if ax is axs[0] else None)
        ax.set_ylabel(label)
        ax.grid(True, lw=0.3)
        ax.legend(loc="upper left", bbox_to_anchor=(1.005, 1.0), fontsize=8, borderaxespad=0)
    axs[-1].set_xlabel("time [s]")
    axs[-1].set_xlim(table.t[0], table.t[-1])
    axs[0].set_title(title, loc="left", fontsize=11)
    fig.align_ylabels(axs)
    fig.subplots_adjust(left=0.08, right=0.86, top=0.95, bottom=0.07, hspace=0.1)
    return fig


def _instants(table, t_c: float, t_d: float) -> list[tuple[int, str]]:
    """Rows to draw the arm at: start, catch, a few during the deceleration, end."""
    wanted = [(0.0, "start"), (t_c, "catch")] + [(t_c + f * t_d, f"decel {f:.0%}") for f in DECEL_FRACTIONS]
    out = [(int(np.argmin(np.abs(table.t - t))), name) for t, name in wanted]
    out.append((len(table) - 1, "end"))
    return out


def arm_figure(spec, table, t_c: float, t_d: float, title: str):
    """Arm poses in the workspace box, the end-effector path, the catch point and the object velocity."""
    import matplotlib
    from matplotlib.figure import Figure
    from matplotlib.patches import Rectangle

    links = np.asarray(spec.arm.links)
    (x0, x1), (y0, y1) = spec.workspace.x, spec.workspace.y
    fig = Figure(figsize=(10, 8.5), dpi=100)
    ax = fig.add_axes([0.09, 0.07, 0.62, 0.85])
    ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, fill=False, ec="0.3", lw=1.2, ls="-.", label="workspace"))
    instants = _instants(table, t_c, t_d)
    shades = [matplotlib.colormaps["viridis"](k) for k in np.linspace(0.0, 0.9, len(instants))]
    for (row, name), color in zip(instants, shades):
        theta = np.cumsum(table.q[row])
        pts = np.vstack([[0.0, 0.0], np.cumsum(links * np.array([np.cos(theta), np.sin(theta)]), axis=1).T])
        ax.plot(pts[:, 0], pts[:, 1], "-o", color=color, lw=2.5, ms=4, alpha=0.9, zorder=3,
                label=f"arm, {name} (t = {table.t[row]:.3f} s)")
    ax.plot(table.p[:, 0], table.p[:, 1], color="tab:red", lw=1.3, zorder=4, label="end-effector path")
    (cx, cy), (vx, vy) = spec.catch.position, spec.catch.velocity
    ax.plot([cx], [cy], marker="*", color="black", ms=14, ls="none", zorder=5,
            label=f"catch point ({cx:g}, {cy:g}) m")
    speed = float(np.hypot(vx, vy))
    scale = 0.2 * max(x1 - x0, y1 - y0) / speed  # drawn length: a fifth of the box
    ax.annotate("", xy=(cx + vx * scale, cy + vy * scale), xytext=(cx, cy), zorder=6,
                arrowprops={"arrowstyle": "-|>", "color": "tab:purple", "lw": 2})
    ax.plot([], [], color="tab:purple", lw=2, label=f"object velocity ({vx:g}, {vy:g}) m/s")
    ax.plot([0.0], [0.0], marker="s", color="black", ms=8, ls="none", zorder=5, label="base")
    pad = 0.05 * max(x1 - x0, y1 - y0)
    ax.set_xlim(min(x0, 0.0) - pad, max(x1, 0.0) + pad)
    ax.set_ylim(min(y0, 0.0) - pad, max(y1, 0.0) + pad)
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(True, lw=0.3)
    ax.set_title(title, loc="left", fontsize=10)
    ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=8, borderaxespad=0)
    return fig
