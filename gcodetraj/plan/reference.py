"""A jerk-limited speed profile along the chords: the planner's first guess of piece durations.

It only proposes durations; the window solve decides what is feasible. Corner speeds come from
the largest circular blend that fits the tubes: a turn of angle theta rounded inside a tube of
radius r has radius R = r / (1/cos(theta/2) - 1).
"""

from __future__ import annotations

import math

import numpy as np

from gcodetraj.numerics import TINY

# The B-spline blend is not a perfect circle; aim below the ideal corner speed.
CORNER_MARGIN = 0.6


def speed_change_distance(v1: float, v2: float, a: float, j: float) -> float:
    """Distance needed to go from v1 to v2 with acceleration <= a and jerk <= j (S-curve)."""
    dv = abs(v2 - v1)
    if dv >= a * a / j:
        return 0.5 * (v1 + v2) * (dv / a + a / j)
    return (v1 + v2) * math.sqrt(dv / j)


def speed_change_time(dv: float, a: float, j: float) -> float:
    dv = abs(dv)
    return dv / a + a / j if dv >= a * a / j else 2.0 * math.sqrt(dv / j)


def reachable_speed(v1: float, length: float, cap: float, a: float, j: float) -> float:
    """The highest speed <= cap reachable from v1 within length (bisection on a monotone map)."""
    if speed_change_distance(v1, cap, a, j) <= length:
        return cap
    lo, hi = v1, cap
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        if speed_change_distance(v1, mid, a, j) <= length:
            lo = mid
        else:
            hi = mid
    return lo


def _traverse_time(length: float, va: float, vb: float, cap: float, a: float, j: float) -> float:
    lo, hi = max(va, vb), cap
    if speed_change_distance(va, hi, a, j) + speed_change_distance(vb, hi, a, j) > length:
        for _ in range(40):
            mid = 0.5 * (lo + hi)
            if speed_change_distance(va, mid, a, j) + speed_change_distance(vb, mid, a, j) <= length:
                lo = mid
            else:
                hi = mid
        peak = lo
    else:
        peak = hi
    ramp = speed_change_distance(va, peak, a, j) + speed_change_distance(vb, peak, a, j)
    cruise = max(length - ramp, 0.0)
    t = speed_change_time(peak - va, a, j) + speed_change_time(peak - vb, a, j)
    return t + (cruise / peak if peak > 0 else 0.0)


def rest_to_rest_time(length: float, cap: float, a: float, j: float) -> float:
    """The jerk-limited S-curve time over a straight length from rest to rest: the least time
    any motion with speed <= cap, |acceleration| <= a and |jerk| <= j along it can take."""
    return _traverse_time(length, 0.0, 0.0, cap, a, j)


def axis_caps(direction: np.ndarray, limits: np.ndarray) -> float:
    """Largest magnitude along a unit direction that keeps every axis within its limit."""
    comp = np.abs(direction)
    with np.errstate(divide="ignore"):
        return float(np.min(np.where(comp > 1e-12, limits / np.maximum(comp, TINY), np.inf)))


def corner_speed(d0, d1, radius: float, len0: float, len1: float, a: float, j: float) -> float:
    cos_t = float(np.clip(d0 @ d1, -1.0, 1.0))
    theta = math.acos(cos_t)
    if theta < 1e-9:
        return math.inf
    if theta > math.pi - 1e-6:
        return 0.0
    half = 0.5 * theta
    sag = 2.0 * math.sin(0.5 * half) ** 2 / math.cos(half)  # 1/cos - 1 without cancellation to 0
    blend = CORNER_MARGIN * radius / sag
    blend = min(blend, 0.5 * min(len0, len1) / math.tan(half))
    return min(math.sqrt(a * blend), (j * blend * blend) ** (1.0 / 3.0))


def durations(lengths, caps, accels, jerks, junction_caps, v_start: float) -> np.ndarray:
    """Piece durations of the profile that starts at v_start and ends at rest.

    ``junction_caps[k]`` caps the speed at the end of piece k (0 for a stop); the last is 0.
    """
    n = len(lengths)
    v = np.empty(n + 1)
    v[0] = v_start
    v[1:] = junction_caps
    for k in range(n):  # forward: what the drives can reach
        v[k + 1] = min(v[k + 1], caps[k], reachable_speed(v[k], lengths[k], max(caps[k], v[k]), accels[k], jerks[k]))
    for k in range(n - 1, -1, -1):  # backward: what they can stop from
        v[k] = min(v[k], reachable_speed(v[k + 1], lengths[k], max(caps[k], v[k + 1]), accels[k], jerks[k])) if k else v[k]
    out = np.empty(n)
    for k in range(n):
        out[k] = _traverse_time(lengths[k], v[k], v[k + 1], max(caps[k], v[k], v[k + 1]), accels[k], jerks[k])
    return out
