"""Coupled mode is monotone: higher limits or a wider tolerance never lengthen the motion."""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from gcodetraj.config import MachineConfig
from gcodetraj.geometry.base import PathControl, Program
from gcodetraj.geometry.line import Line
from gcodetraj.plan import coupled, polish, stretches
from gcodetraj.plan.coupled import plan_coupled

V, A, J = 80.0, 500.0, 10000.0
# Relative slack of the comparison. A move between stops gets its duration bisected to 2^-10 of
# the bracket between the reference and a feasible plan, and where one raised limit is not the
# binding one the window LPs (feasibility problems) may return another vertex, which the
# committed pieces carry forward. Of 40 random programs of lines one moved by +1.0e-3 (j doubled
# on a sharp two-line corner at 0.05 mm), the other 39 by less than 1e-6.
# Arcs are not in this test: at 0.05 mm their chord windows still moved by up to +1.4 %.
SLACK = 2e-3


def square(feed: float) -> Program:
    pts = np.array([[0, 0, 0], [10, 0, 0], [10, 10, 0], [0, 10, 0], [0, 0, 0]], dtype=float)
    segs = [Line(pts[i], pts[i + 1], i + 2, feed, PathControl()) for i in range(4)]
    return Program("square.nc", pts[0], segs)


def motion(program: Program, scale=(1.0, 1.0, 1.0), tol: float = 0.2) -> float:
    config = MachineConfig.model_validate({
        "limits": {"vmax": [V * scale[0]] * 3, "amax": [A * scale[1]] * 3, "jmax": [J * scale[2]] * 3},
        "planner": {"tolerance": tol}})
    return plan_coupled(program, config).trajectory.duration


def test_square_at_f600_is_not_slower_with_ten_times_the_limits():
    # the case: 4.42 s at v 80, a 500, j 10000, 5.86 s at ten and a hundred times those
    times = [motion(square(10.0), (s, s, s)) for s in (1.0, 10.0, 100.0)]
    assert times[1] <= times[0] and times[2] <= times[1]


def test_limit_blind_point_count_breaks_it(monkeypatch):
    """The check above fails with the old count, taken from v a / j instead of the length, when
    exact mode's stop-at-every-corner plan (stretches.py, faster there) is not compared and the
    rolling horizon's plan is not polished (polish.py, which retimes it: 4.18 against 4.03 s)."""
    def old(self, p, most):
        scale = float(np.min(self.lim.vmax) * np.min(self.lim.amax) / np.min(self.lim.jmax))
        return int(np.clip(coupled.MIN_CONTROL + round(2 * p.length / scale), coupled.MIN_CONTROL, most))
    monkeypatch.setattr(coupled._Horizon, "points", old)
    monkeypatch.setattr(stretches.ExactRun, "faster_than", lambda self, time: None)
    monkeypatch.setattr(polish, "refine_factor", lambda ns, reference_time: 0)
    assert motion(square(10.0), (10.0, 10.0, 10.0)) > 1.2 * motion(square(10.0))


moves = st.lists(st.tuples(st.floats(0.5, 25.0), st.floats(0.0, 2 * np.pi)), min_size=1, max_size=4)


def polyline(steps, feed: float) -> Program:
    pts = [np.zeros(3)]
    for length, heading in steps:
        pts.append(np.round(pts[-1] + length * np.array([np.cos(heading), np.sin(heading), 0.0]), 3))
    segs = [Line(a, b, i + 2, feed, PathControl()) for i, (a, b) in enumerate(zip(pts, pts[1:])) if np.linalg.norm(b - a) > 1e-6]
    return Program("p.nc", pts[0], segs)


@settings(max_examples=25, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(steps=moves, feed=st.sampled_from([5.0, 10.0, 50.0, 1e5]),
       which=st.sampled_from(["v", "a", "j", "all", "tol"]), factor=st.sampled_from([1.5, 2.0, 10.0]),
       tol=st.sampled_from([0.2, 0.05, 0.01]))
@example(steps=[(10.0, 0.0), (10.0, np.pi / 2), (10.0, np.pi), (10.0, 1.5 * np.pi)], feed=10.0,
         which="all", factor=10.0, tol=0.2)
def test_higher_limits_or_wider_tolerance_never_lengthen_the_motion(steps, feed, which, factor, tol):
    program = polyline(steps, feed)
    if not program.segments:
        return
    scale = tuple(factor if which in (q, "all") else 1.0 for q in ("v", "a", "j"))
    wider = min(tol * factor, 0.5) if which == "tol" else tol
    assert motion(program, scale, wider) <= motion(program, tol=tol) * (1.0 + SLACK)
