"""Planners: coupled (rolling-horizon reshaping), exact (parameter domain), pareto, catch."""
