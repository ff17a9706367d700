"""Plots (matplotlib, Agg backend), imported only when a plot is asked for.

Entry calls: gcodetraj.plot.render.render_plots (`gcodetraj plot`: a compiled table) and
gcodetraj.plot.front.front_figure (`gcodetraj pareto --plot`: the time-jerk front).
"""
