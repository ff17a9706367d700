"""Exact mode on a straight chain: the jerk-limited S-curve, in closed form.

Along a fixed direction d every per-axis limit is a limit on the path's own derivatives (|d_i s'|
<= vmax_i, so s' <= min_i vmax_i / |d_i|, and the same for s'' and s'''), and from rest to rest
under |s'| <= V, |s''| <= A, |s'''| <= J the 7-phase S-curve (jerk +J, 0, -J, cruise, -J, 0, +J,
some phases empty) is the least-time motion. So a straight chain with one feed needs no NLP: each
phase is a cubic in time, written exactly as one Bezier piece (a clamped cubic with 4 control
points). Within a phase the speed is monotone, so its control points stay between the phase's end
values, and the hull bounds hold as well as the limits themselves. The second half is the mirror
image of the first, so the motion ends exactly at rest at the chain's end. Entry call:
straight_chain_pieces.
"""

from __future__ import annotations

import math

import numpy as np

from gcodetraj.plan import reference
from gcodetraj.plan.exact_path import Chain
from gcodetraj.trajectory import TrajectoryPiece

# Share of each limit the profile uses: leaves the sampled finite differences room for rounding.
LIMIT_SHARE = 1.0 - 1e-6
MIN_PHASE_S = 1e-12  # shorter jerk and hold phases are left out (their effect is below rounding)
ROUNDING_ULPS = 1  # rounding of each of a phase's points: twice the half ulp of a + s d, at most
LIMIT_ROOM = (1.0 - LIMIT_SHARE) / 10  # rounding below this share needs no room of its own
ROUNDING_ROOM = 1e-5  # a hold whose rounding takes more of the limit goes (see _rounding_proof)
# A cruise's acceleration and jerk are 0: its rounding may take this share of the limits. The
# cost of a longer cruise is first order in time (the cruise's bound is active): 3e-4 at 1e-5.
CRUISE_ROOM = 0.1
EPS = float(np.finfo(float).eps)


def straight_chain_pieces(chain: Chain, limits) -> list[TrajectoryPiece] | None:
    """The S-curve pieces of a chain of collinear lines (or rapids) with one feed, else None."""
    segs = [s.seg for s in chain.subs]
    if any(s.kind not in ("line", "rapid") for s in segs) or len({s.feed for s in segs}) != 1:
        return None
    a = chain.subs[0].seg.at(np.array([chain.subs[0].u0]))[0]
    b = chain.subs[-1].seg.at(np.array([chain.subs[-1].u1]))[0]
    length = float(np.linalg.norm(b - a))
    if length <= 0.0:
        return None
    d = (b - a) / length
    vmax, amax, jmax = limits
    speed = min(reference.axis_caps(d, vmax), segs[0].feed) * LIMIT_SHARE
    accel, jerk = reference.axis_caps(d, amax) * LIMIT_SHARE, reference.axis_caps(d, jmax) * LIMIT_SHARE
    size = float(max(np.abs(a).max(), np.abs(b).max()))
    phases = _rounding_proof(length, speed, accel, jerk, size, float(np.min(amax)), float(np.min(jmax)))
    starts = [float(np.linalg.norm(s.seg.at(np.array([s.u0]))[0] - a)) for s in chain.subs]
    lines = [s.seg.line for s in chain.subs]
    out = []
    for s0, ctrl_s, h, _ in phases:
        marks = _marks(ctrl_s, s0, starts, lines)
        out.append(TrajectoryPiece(a + np.outer(ctrl_s, d), h, 3, marks))
    return out


def _rounding_proof(length: float, speed: float, accel: float, jerk: float, size: float, a_low: float,
                    j_low: float) -> list:
    """The phases, with room for the rounding of the points (absolute coordinates up to ``size``):
    differenced over a short phase it is part of its acceleration and jerk (a ramp at 982152
    mm/s^3 and 50 mm/s^2 lasts 51 us, and the rounding at 57 mm moved its jerk by 2e-6). A hold
    too short to carry it is left out; the shortest ramp (and hold) lowers the limits by it where
    it is more than LIMIT_ROOM (nearly always it is far less: the same plan as before); the
    bisection's leftover cruise (down to 1e-13 s, where the rounding read as acceleration was
    1e17 times the limit) is lengthened by a slightly lower top speed (at most 1e-5 of the time
    on the lines of tests/test_exact.py)."""
    phases = _phases(length, speed, accel, jerk)
    hold, ramp = _shortest(phases, "hold"), _shortest(phases, "ramp")  # the ramp is a / j with a hold
    no_hold = _rounding(size, hold, 2, a_low) > ROUNDING_ROOM
    a_room = _rounding(size, min(ramp, math.inf if no_hold else hold), 2, a_low)
    j_room = _rounding(size, ramp, 3, j_low)
    if no_hold or max(a_room, j_room) > LIMIT_ROOM:  # else within the room LIMIT_SHARE leaves
        accel *= max(0.5, 1.0 - a_room)
        jerk *= max(0.5, 1.0 - j_room)
        if no_hold:
            speed = min(speed, accel * accel / jerk)
        phases = _phases(length, speed, accel, jerk)
    orders = ((2, a_low), (3, j_low))
    if max(_rounding(size, _shortest(phases, "cruise"), k, lim) for k, lim in orders) > CRUISE_ROOM:
        least = max((_rounding(size, 1.0, k, lim) / CRUISE_ROOM) ** (1.0 / k) for k, lim in orders)
        peak = reference.reachable_speed(0.0, 0.5 * length, speed, accel, jerk)
        # the ramps reach `top`, and the distance they take falls by at least peak / top per unit of
        # peak (v / a + a / 2j, or 1.5 v / top without a hold): this much lower leaves a cruise >= least
        top = min(accel, math.sqrt(peak * jerk))
        if peak > top * least:
            phases = _phases(length, peak - 0.5 * top * least, accel, jerk)
    return phases


def _phases(length: float, speed: float, accel: float, jerk: float) -> list[tuple[float, np.ndarray, float, str]]:
    """(start distance, the 4 Bezier control values of s, duration, kind: ramp, hold or cruise)
    of each non-empty phase."""
    # the highest speed from which the chain can still stop: up to it and down again in length / 2
    # each; the bisection ends on the feasible side, so the cruise below is never negative
    peak = reference.reachable_speed(0.0, 0.5 * length, speed, accel, jerk)
    ramp = accel / jerk if peak >= accel * accel / jerk else math.sqrt(peak / jerk)
    hold = max(peak / accel - accel / jerk, 0.0) if peak >= accel * accel / jerk else 0.0
    half, state = [], (0.0, 0.0, 0.0)  # (s, v, a) at the start of each phase
    for j, h, kind in ((jerk, ramp, "ramp"), (0.0, hold, "hold"), (-jerk, ramp, "ramp")):
        if h >= MIN_PHASE_S:
            half.append((state, j, h, kind))
            state = _advance(state, j, h)
    reach = state[0]
    cruise = (length - 2.0 * reach) / peak
    out = [(s0, _bezier(s0, v0, a0, j, h), h, kind) for (s0, v0, a0), j, h, kind in half]
    if cruise > 0.0:  # however short: leaving it out would jump by its length
        out.append((reach, np.array([reach, reach + peak * cruise / 3, length - reach - peak * cruise / 3,
                                     length - reach]), cruise, "cruise"))
    for (s0, v0, a0), j, h, kind in reversed(half):  # the mirror image, backwards from rest at the end
        ctrl = length - _bezier(s0, v0, a0, j, h)[::-1]
        out.append((float(ctrl[0]), ctrl, h, kind))
    return out


def _shortest(phases, kind: str) -> float:
    return min((h for _, _, h, k in phases if k == kind), default=math.inf)


def _rounding(size: float, h: float, k: int, limit: float) -> float:
    """The share of ``limit`` that ROUNDING_ULPS ulps of points of this size can add to the k-th
    derivative of a phase lasting h (a Bezier's k-th difference, times its factors 3, 6, 6)."""
    return ROUNDING_ULPS * 2.0 ** k * 6.0 * EPS * size / (h ** k * limit)


def _advance(state, j: float, h: float):
    s, v, a = state
    return (s + v * h + a * h * h / 2 + j * h ** 3 / 6, v + a * h + j * h * h / 2, a + j * h)


def _bezier(s: float, v: float, a: float, j: float, h: float) -> np.ndarray:
    """Control values of s(t) = s + v t + a t^2 / 2 + j t^3 / 6 on [0, h] as a cubic Bezier."""
    end = _advance((s, v, a), j, h)[0]
    return np.array([s, s + v * h / 3, s + 2 * v * h / 3 + a * h * h / 6, end])


def _marks(ctrl: np.ndarray, s0: float, starts: list[float], lines: list[int]) -> tuple[tuple[float, int], ...]:
    """(tau, line) of the lines in force on this phase: the line at its start, then each line
    that starts inside it, at the tau where s passes that line's start (s is monotone)."""
    end = float(ctrl[-1])
    current = max((i for i, st in enumerate(starts) if st <= s0), default=0)
    marks = [(0.0, lines[current])]
    for i in range(current + 1, len(starts)):
        if starts[i] >= end:
            break
        if lines[i] == marks[-1][1]:
            continue
        lo, hi = 0.0, 1.0
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            b = (1 - mid) ** 3 * ctrl[0] + 3 * (1 - mid) ** 2 * mid * ctrl[1] + 3 * (1 - mid) * mid ** 2 * ctrl[2] \
                + mid ** 3 * ctrl[3]
            lo, hi = (mid, hi) if b < starts[i] else (lo, mid)
        marks.append((max(hi, marks[-1][0]), lines[i]))
    return tuple(marks)
