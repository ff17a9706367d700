"""Exact mode's closed-form S-curve on straight chains (plan/scurve.py)."""

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from gcodetraj.config import load_machine
from gcodetraj.emit.sample import sample
from gcodetraj.gcode.load import load_program
from gcodetraj.plan import scurve
from gcodetraj.plan.exact import plan_exact
from gcodetraj.plan.exact_path import smooth_chains
from gcodetraj.plan.exact_time import PathPiece
from gcodetraj.verify import verify_table
from tests.test_exact import s_curve_time


def _plan(tmp_path, text, limits):
    f = tmp_path / "p.ngc"
    f.write_text(text)
    program = load_program(str(f))
    config = load_machine(None, {"limits": limits})
    plan = plan_exact(program, config)
    check = verify_table(sample(plan.trajectory, config.planner.period), program, config.limits.to_limits(),
                         lambda s: 1e-6)
    return program, plan, check


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(length=st.floats(1e-3, 500.0), v=st.floats(5.0, 300.0), a=st.floats(50.0, 5000.0),
       j=st.floats(1e3, 1e6), feed=st.sampled_from([600.0, 3000.0, 1e6]))
# a ramp of 51 us ending at 57 mm: the points' rounding took its jerk 2e-6 past the limit
@example(length=57.34765625, v=50.0, a=50.0, j=982152.0, feed=3000.0)
def test_a_line_takes_the_analytic_time_and_passes_the_dense_check(tmp_path, length, v, a, j, feed):
    """Every case of the profile (v, a reached or not) against the independent formula of
    test_exact.py; the sampled table meets every limit and rests at both ends."""
    _, plan, check = _plan(tmp_path, f"G21 G90\nG0 X0 Y0\nG1 X{length:.6f} F{feed}\nM2\n",
                           {"vmax": v, "amax": a, "jmax": j})
    want = s_curve_time(round(length, 6), min(v, feed / 60.0), a, j)
    # the limits keep room for the points' rounding on short ramps (up to 2e-5 here: scurve._rounding)
    assert plan.trajectory.duration == pytest.approx(want, rel=3e-5)
    assert plan.stats.nlp_solves == 0
    assert check.ok, check.summary()


def test_a_profile_past_the_limits_fails_the_dense_check(tmp_path, monkeypatch):
    """The dense check is what holds the closed form to the limits: 0.1 % past them fails it."""
    text = "G21 G90\nG0 X0 Y0\nG1 X5 F100000\nM2\n"
    assert _plan(tmp_path, text, {"vmax": 80, "amax": 500, "jmax": 10000})[2].ok
    monkeypatch.setattr(scurve, "LIMIT_SHARE", 1.001)
    check = _plan(tmp_path, text, {"vmax": 80, "amax": 500, "jmax": 10000})[2]
    assert not check.ok
    assert {c.name for c in check.checks if not c.ok} & {"acceleration-from-positions", "jerk-from-positions"}


def test_collinear_lines_keep_their_own_source_lines(tmp_path):
    """One chain of three collinear lines: every row is labelled with the line it is on."""
    text = "G21 G90\nG0 X0 Y0\nF6000\nG1 X3 Y4\nG1 X6 Y8\nG1 X30 Y40\nM2\n"
    program, plan, check = _plan(tmp_path, text, {"vmax": 80, "amax": 500, "jmax": 10000})
    assert check.ok, check.summary()
    table = sample(plan.trajectory, 0.001)
    dist = np.linalg.norm(table.p[:, :2], axis=1)
    want = np.where(dist < 5.0, 4, np.where(dist < 10.0, 5, 6))
    near = (np.abs(dist - 5.0) > 1e-6) & (np.abs(dist - 10.0) > 1e-6)
    assert np.array_equal(table.line[near], want[near])


def test_other_chains_keep_the_nlp(tmp_path):
    """Arcs, and collinear lines of two feeds (the profile is not one S-curve), are solved by IPOPT."""
    for text in ("G21 G17 G90\nG0 X0 Y0\nG2 X20 Y0 I10 J0 F3000\nM2\n",
                 "G21 G90\nG0 X0 Y0\nG1 X10 F3000\nG1 X20 F600\nM2\n"):
        f = tmp_path / "q.ngc"
        f.write_text(text)
        chains = smooth_chains(load_program(str(f)))
        limits = tuple(load_machine(None).limits.to_limits())
        assert scurve.straight_chain_pieces(chains[-1], limits) is None
        plan = plan_exact(load_program(str(f)), load_machine(None))
        assert isinstance(plan.trajectory.pieces[-1], PathPiece)


@pytest.mark.parametrize("length, v, a, j", [(1.398, 118.094, 328.032, 1367.2), (14.925, 292.385, 3121.226, 340951.9)])
def test_every_phase_keeps_the_limits_however_short(tmp_path, length, v, a, j):
    """Within every piece, not only at the table's samples: these lines left the bisection a
    cruise of 1e-12 s, whose points' rounding read as acceleration there (1e17 times the limit
    before; a sample lands in such a cruise about once in 1e9 lines)."""
    _, plan, _ = _plan(tmp_path, f"G21 G90\nG0 X0 Y0\nG1 X{length:.6f} F1000000\nM2\n",
                       {"vmax": v, "amax": a, "jmax": j})
    durations = np.array([p.duration for p in plan.trajectory.pieces])
    starts = np.concatenate([[0.0], np.cumsum(durations)[:-1]])
    for at in (0.25, 0.5, 0.75):
        _, vel, acc, jerk = plan.trajectory.at(starts + at * durations)
        assert np.abs(vel).max() <= v and np.abs(acc).max() <= a and np.abs(jerk).max() <= j
