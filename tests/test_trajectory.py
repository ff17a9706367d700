import numpy as np
import pytest

from gcodetraj.spline.bspline import basis_matrix, clamped_knots
from gcodetraj.trajectory import Trajectory, TrajectoryPiece


def rest_to_rest(a, b, n=8):
    """Control points of a cubic that starts and ends at rest: three equal points at each end."""
    w = np.clip((np.arange(n) - 2) / (n - 5), 0, 1)[:, None]
    return np.asarray(a, float) + w * (np.asarray(b, float) - np.asarray(a, float))


def three_pieces():
    rng = np.random.default_rng(4)
    wiggle = rest_to_rest((10, 0, 0), (20, 5, 1), 10)
    wiggle[3:-3] += rng.normal(size=(4, 3))
    return [
        TrajectoryPiece(rest_to_rest((0, 0, 0), (10, 0, 0)), 0.5, 3, ((0.0, 3), (0.5, 4))),
        TrajectoryPiece(wiggle, 0.25, 3, ((0.0, 5),)),
        TrajectoryPiece.dwell((20, 5, 1), 0.1, 6),
    ]


def test_at_is_the_bspline_with_the_chain_rule():
    pieces = three_pieces()
    traj = Trajectory(pieces)
    assert traj.duration == pytest.approx(0.85)
    np.testing.assert_allclose(traj.breaks, [0.0, 0.5, 0.75])
    piece, start = pieces[1], traj.breaks[1]
    tau = np.linspace(0, 1, 41)
    p, v, a, j = traj.at(start + tau * piece.duration)
    knots = clamped_knots(3, 10)
    for r, got in enumerate((p, v, a, j)):
        want = basis_matrix(knots, 3, tau, r) @ piece.ctrl / piece.duration**r
        # tau = 1 is the next piece's start, whose jerk differs
        np.testing.assert_allclose(got[:-1], want[:-1], rtol=1e-12, atol=1e-9)


def test_derivatives_match_finite_differences_in_time():
    traj = Trajectory(three_pieces())
    t = np.linspace(0.01, 0.84, 300)
    h = 1e-7
    now = traj.at(t)
    plus, minus = traj.at(t + h), traj.at(t - h)
    for r in range(3):
        fd = (plus[r] - minus[r]) / (2 * h)
        keep = np.all(np.abs(fd - now[r + 1]) <= 1e-4 * (np.abs(now[r + 1]).max() + 1), axis=1)
        # the jerk of a cubic jumps at knots; everything else is smooth
        assert keep.mean() > (0.9 if r == 2 else 0.999)


def test_ends_rest_and_dwell():
    traj = Trajectory(three_pieces())
    p, v, a, j = traj.at([0.0, traj.duration])
    np.testing.assert_array_equal(p, [[0, 0, 0], [20, 5, 1]])
    assert np.all(v == 0) and np.all(a == 0)
    p, v, a, j = traj.at(np.linspace(0.75, 0.85, 11))
    assert np.all(p == [20, 5, 1]) and not v.any() and not a.any() and not j.any()


def test_vectorised_over_unsorted_times_and_piece_shapes():
    pieces = three_pieces() + [TrajectoryPiece(rest_to_rest((20, 5, 1), (0, 0, 0), 12), 0.3, 5)]
    traj = Trajectory(pieces)
    t = np.random.default_rng(5).uniform(0, traj.duration, 500)
    together = traj.at(t)
    one_by_one = [traj.at([x]) for x in t]
    for r in range(4):
        np.testing.assert_allclose(together[r], np.concatenate([o[r] for o in one_by_one]), rtol=1e-13, atol=1e-9)


def test_line_at_follows_the_marks():
    traj = Trajectory(three_pieces())
    lines = traj.line_at([0.0, 0.2, 0.25, 0.3, 0.5, 0.6, 0.75, 0.85])
    assert lines.tolist() == [3, 3, 4, 4, 5, 5, 6, 6]


def test_bad_pieces_and_times_are_refused():
    ctrl = rest_to_rest((0, 0, 0), (1, 0, 0))
    with pytest.raises(ValueError):
        TrajectoryPiece(ctrl, 0.0)
    with pytest.raises(ValueError):
        TrajectoryPiece(ctrl[:3], 1.0)
    with pytest.raises(ValueError):
        TrajectoryPiece(ctrl, 1.0, 3, ((0.5, 1),))
    with pytest.raises(ValueError):
        Trajectory([])
    traj = Trajectory([TrajectoryPiece(ctrl, 1.0)])
    with pytest.raises(ValueError):
        traj.at([1.1])
    assert not traj.pieces[0].ctrl.flags.writeable


def test_piece_starts_are_exact_after_hours_of_motion():
    """tiger.nc (19,000 s) failed the dense check: a plain running sum of the durations put
    each piece up to half an ulp of t off its true start, a position jump of |v| ulp / 2 that
    the third differences over 1 ms lift past jmax. Local times must be exact."""
    from fractions import Fraction

    long_wait, short_wait = 16498.3, 0.7000000000000001
    exact = Fraction(long_wait) + Fraction(short_wait)
    assert abs(Fraction(long_wait + short_wait) - exact) > 1e-13  # a plain sum rounds here
    rng = np.random.default_rng(3)
    motion = TrajectoryPiece(np.cumsum(rng.uniform(5.0, 10.0, (8, 3)), axis=0), 0.25)
    traj = Trajectory([TrajectoryPiece.dwell(motion.ctrl[0], long_wait, 1),
                       TrajectoryPiece.dwell(motion.ctrl[0], short_wait, 2), motion])
    alone = Trajectory([motion])
    t = float(exact) + np.linspace(0.001, 0.249, 50)
    local = np.array([float(Fraction(x) - exact) for x in t])
    for got, want in zip(traj.at(t), alone.at(local)):
        scale = np.max(np.abs(want)) + 1.0
        assert np.max(np.abs(got - want)) <= 1e-12 * scale
