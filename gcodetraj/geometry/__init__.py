"""Segment objects: Line, Arc (helix), Spline (Bezier, NURBS), and the non-motion items."""
