"""Plots of a compiled table (matplotlib, Agg backend). Imported only by `gcodetraj plot`.

Entry call: gcodetraj.plot.render.render_plots.
"""
