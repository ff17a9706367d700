"""B-spline core: basis, evaluation, derivative control points, hull bounds, fitting."""
