"""The reduced-impact catch of a planar 3-link arm (thesis 5.4, `gcodetraj catch`).

spec.py (the TOML spec) -> plan.py (joint B-spline, deceleration time) -> table.py (the
gcodetraj-joints-1 CSV); kinematics.py is the arm, plot.py its figures. Nothing here touches
a G-code Program, a Segment or a Trajectory.
"""
