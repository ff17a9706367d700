"""Write the two figures of a compiled table: STEM-path.FMT and STEM-motion.FMT.

Given a catch spec (.toml) and its joint table, the catch figures instead (plot/catch.py).
"""

from __future__ import annotations

import os

from gcodetraj.errors import GcodetrajError, SourceSpot

FORMATS = ("png", "svg")


def _title(program_path: str, table, tolerance_mm: float) -> str:
    meta = table.meta
    mode = meta.get("mode", "coupled")
    tol = meta.get("tolerance_mm", tolerance_mm)
    return f"{os.path.basename(program_path)} — mode {mode}, tolerance {float(tol):g} mm"


def _is_catch(program_path: str, table_path: str) -> bool:
    """A catch spec (.toml) or a joint table selects the catch figures; both must then be given."""
    from gcodetraj.catch.table import FORMAT, is_joints_csv

    spec = str(program_path).lower().endswith(".toml")
    if is_joints_csv(table_path) and not spec:
        raise GcodetrajError(f"a {FORMAT} table (from `gcodetraj catch`): plot it with the catch spec it was "
                             f"planned from (SPEC.toml), not {program_path}", SourceSpot(str(table_path)))
    return spec


def render_plots(program_path: str, table_path: str, config, outdir: str | None = None, fmt: str = "png",
                 start=(0.0, 0.0, 0.0)) -> list[str]:
    """Draw (a) geometry and path with zooms and (b) v, a, j and speed; returns the files written."""
    try:
        import matplotlib
    except ImportError:
        raise GcodetrajError("plot needs matplotlib: pip install 'gcodetraj[plot]'") from None
    matplotlib.use("Agg", force=True)
    from gcodetraj.emit.read import read_table
    from gcodetraj.gcode.load import load_program
    from gcodetraj.plot.kinematics import kinematics_figure
    from gcodetraj.plot.path import path_figure

    if fmt not in FORMATS:
        raise GcodetrajError(f"plot format must be one of {', '.join(FORMATS)}, got {fmt!r}")
    if _is_catch(program_path, table_path):
        from gcodetraj.catch.plot import render_catch_plots

        return render_catch_plots(program_path, table_path, outdir, fmt)
    program = load_program(program_path, start, config.gcode_options())
    table = read_table(table_path, program_path)
    if not len(table) or not program.segments:
        raise GcodetrajError("nothing to plot: the program has no motion or the table no rows")
    outdir = outdir or os.path.dirname(os.path.abspath(table_path))
    title = _title(program_path, table, config.planner.tolerance)
    stem = os.path.splitext(os.path.basename(table_path))[0]
    figures = {"path": path_figure(program, table, config.planner.tolerance_for, title),
               "motion": kinematics_figure(program, table, config.limits.to_limits(), title)}
    from gcodetraj.plot.save import save_figures

    return save_figures(figures, outdir, stem, fmt)
