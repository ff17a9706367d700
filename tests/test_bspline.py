from math import comb

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gcodetraj.spline.bspline import (
    basis_matrix,
    bezier_pieces,
    clamped_knots,
    derivative_control_points,
    derivative_operator,
    insert_knot,
)

splines = st.tuples(st.integers(1, 5), st.integers(0, 10), st.integers(0, 2**32 - 1)).map(
    lambda t: (t[0], t[0] + 1 + t[1], np.random.default_rng(t[2]))
)


def _ctrl(rng, n):
    return rng.normal(size=(n, 3)) * 10


def test_clamped_knots_shape_and_cache():
    k = clamped_knots(3, 8)
    np.testing.assert_allclose(k, [0, 0, 0, 0, 0.2, 0.4, 0.6, 0.8, 1, 1, 1, 1], rtol=0, atol=1e-15)
    assert clamped_knots(3, 8) is k
    assert not k.flags.writeable
    with pytest.raises(ValueError):
        clamped_knots(3, 3)


@given(splines)
@settings(max_examples=40, deadline=None)
def test_partition_of_unity_and_ends(spline):
    p, n, rng = spline
    knots = clamped_knots(p, n)
    u = np.concatenate([[0.0, 1.0], rng.uniform(0, 1, 50), knots])
    basis = basis_matrix(knots, p, u)
    assert np.all(basis >= -1e-15)
    np.testing.assert_allclose(basis.sum(axis=1), 1.0, atol=1e-14)
    ctrl = _ctrl(rng, n)
    np.testing.assert_array_equal(basis_matrix(knots, p, [0.0, 1.0]) @ ctrl, ctrl[[0, -1]])
    for r in range(1, p + 1):  # derivatives of a constant vanish
        np.testing.assert_allclose(basis_matrix(knots, p, u, r).sum(axis=1), 0.0, atol=1e-8)


def test_derivatives_match_finite_differences():
    rng = np.random.default_rng(1)
    for p, n in ((2, 5), (3, 8), (3, 14), (5, 9)):
        knots = clamped_knots(p, n)
        ctrl = _ctrl(rng, n)
        u = np.linspace(0.013, 0.987, 97)
        h = 1e-6
        for r in range(1, p + 1):
            fd = (basis_matrix(knots, p, u + h, r - 1) - basis_matrix(knots, p, u - h, r - 1)) @ ctrl / (2 * h)
            exact = basis_matrix(knots, p, u, r) @ ctrl
            scale = np.abs(exact).max() + 1
            # a jump of the top derivative at a knot spoils the difference there only
            if r == p:
                keep = np.min(np.abs(u[:, None] - knots[None, :]), axis=1) > 2 * h
                fd, exact = fd[keep], exact[keep]
            assert np.abs(fd - exact).max() <= 1e-5 * scale


def test_derivative_operator_levels_and_cache():
    knots = clamped_knots(3, 8)
    d1 = derivative_operator(knots, 3, 1)
    assert d1.shape == (7, 8) and not d1.flags.writeable
    assert derivative_operator(knots, 3, 1) is d1
    assert derivative_operator(knots, 3, 3).shape == (5, 8)
    # level r is level 1 applied to the level r - 1 curve on its own, trimmed knots
    ctrl = _ctrl(np.random.default_rng(2), 8)
    c1 = derivative_control_points(ctrl, knots, 3, 1)
    c2 = derivative_control_points(ctrl, knots, 3, 2)
    np.testing.assert_allclose(c2, derivative_control_points(c1, knots[1:-1], 2, 1), rtol=1e-13)


@given(splines)
@settings(max_examples=60, deadline=None)
def test_hull_bounds_every_derivative(spline):
    p, n, rng = spline
    knots = clamped_knots(p, n)
    ctrl = _ctrl(rng, n)
    u = np.linspace(0, 1, 2001)
    for r in range(p + 1):
        values = np.abs(basis_matrix(knots, p, u, r) @ ctrl).max(axis=0)
        bound = np.abs(derivative_control_points(ctrl, knots, p, r)).max(axis=0)
        assert np.all(values <= bound * (1 + 1e-12) + 1e-12)


@given(splines)
@settings(max_examples=40, deadline=None)
def test_bezier_pieces_are_the_curve_and_bound_each_span(spline):
    p, n, rng = spline
    knots = clamped_knots(p, n)
    ctrl = _ctrl(rng, n)
    pieces = bezier_pieces(ctrl, knots, p)
    ends = np.unique(knots)
    assert pieces.shape == (len(ends) - 1, p + 1, 3)
    w = np.linspace(0, 1, 33)
    bern = np.stack([comb(p, i) * w**i * (1 - w) ** (p - i) for i in range(p + 1)], axis=1)
    for s in range(len(ends) - 1):
        u = ends[s] + w * (ends[s + 1] - ends[s])
        curve = basis_matrix(knots, p, u) @ ctrl
        np.testing.assert_allclose(bern @ pieces[s], curve, atol=1e-9)
        assert np.all(np.abs(curve) <= np.abs(pieces[s]).max(axis=0) + 1e-9)


def test_insert_knot_keeps_the_curve():
    rng = np.random.default_rng(3)
    knots = clamped_knots(3, 9)
    ctrl = _ctrl(rng, 9)
    u = np.linspace(0, 1, 301)
    for x in (1e-9, 0.1, 1 / 6, 0.5, 1 - 1e-9):
        new_ctrl, new_knots = insert_knot(ctrl, knots, 3, x)
        assert len(new_ctrl) == 10 and len(new_knots) == len(knots) + 1
        np.testing.assert_allclose(basis_matrix(new_knots, 3, u) @ new_ctrl, basis_matrix(knots, 3, u) @ ctrl,
                                   atol=1e-12)
    with pytest.raises(ValueError):
        insert_knot(ctrl, knots, 3, 1.0)


def test_outside_domain_is_refused():
    with pytest.raises(ValueError):
        basis_matrix(clamped_knots(3, 6), 3, [1.0 + 1e-9])


def _printed_erratum3(ctrl, knots, p, order):
    """(5.13)-(5.15) as printed: the velocity level's knot difference u_{i+p+1} - u_{i+1} at every level."""
    c = np.asarray(ctrl, dtype=float)
    for r in range(1, order + 1):
        i = np.arange(len(c) - 1)
        c = (p - r + 1) / (knots[i + p + 1] - knots[i + 1])[:, None] * (c[1:] - c[:-1])
    return c


def test_printed_erratum3_formula_breaks_the_hull_bound():
    p, n = 3, 10
    knots = clamped_knots(p, n)
    ctrl = np.zeros((n, 3))
    ctrl[:, 0] = [0, 0, 0, 0, 1, -1, 0, 0, 0, 0]  # largest curvature mid-curve
    u = np.linspace(0, 1, 20001)
    for order in (2, 3):
        true_max = np.abs(basis_matrix(knots, p, u, order) @ ctrl).max(axis=0)[0]
        right = np.abs(derivative_control_points(ctrl, knots, p, order)).max(axis=0)[0]
        printed = np.abs(_printed_erratum3(ctrl, knots, p, order)).max(axis=0)[0]
        assert right >= true_max * (1 - 1e-12)
        assert printed < 0.9 * true_max  # the printed "bound" lies below the curve's own maximum
    # at the velocity level both agree
    np.testing.assert_allclose(_printed_erratum3(ctrl, knots, p, 1), derivative_control_points(ctrl, knots, p, 1))
