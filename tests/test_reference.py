"""The reference profile's corner speeds at nearly straight junctions."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gcodetraj.plan.reference import corner_speed


@pytest.mark.parametrize("theta", [1.5e-9, 1e-8, 1e-6, 1e-3, 0.5, 2.0])
def test_corner_speed_is_defined_for_every_turn(theta):
    """rgh.ngc (LinuxCNC tests) turns by ~1e-8 rad: 1/cos(theta/2) - 1 rounded to 0 and divided."""
    d0 = np.array([1.0, 0.0, 0.0])
    d1 = np.array([math.cos(theta), math.sin(theta), 0.0])
    v = corner_speed(d0, d1, 0.2, 10.0, 10.0, 500.0, 10000.0)
    assert v > 0 and not math.isnan(v)


def test_corner_speed_falls_as_the_turn_sharpens():
    d0 = np.array([1.0, 0.0, 0.0])
    speeds = [corner_speed(d0, np.array([math.cos(t), math.sin(t), 0.0]), 0.2, 1.0, 1.0, 500.0, 10000.0)
              for t in (1e-4, 1e-2, 0.3, 1.0, 2.5)]
    assert all(a >= b for a, b in zip(speeds, speeds[1:])) and speeds[-1] < speeds[0]
