"""The velocity+acceleration lower bound of a program in exact mode: each of exact mode's
smooth pieces (rest to rest) traversed time-optimally under per-axis v and a limits and the
feed, without jerk (gcodetraj/plan/phase_plane.py), plus the program's dwells. No trajectory
that keeps the limits along the same path, jerk-limited or not, is faster."""

from __future__ import annotations

from gcodetraj.geometry.base import Dwell, Program
from gcodetraj.geometry.spline import Spline
from gcodetraj.plan.exact_path import Chain, Ease, SmoothPath, smooth_chains
from gcodetraj.plan.phase_plane import motion_time, speed_profile


def piece_bound(chain: Chain, limits, points: int) -> float:
    """The v+a time-optimal rest-to-rest motion time of one smooth piece (s)."""
    path = SmoothPath(chain, Ease(0.5))  # the phase plane uses the chain's own u: no ramps
    return motion_time(*speed_profile(path, limits, points))


def program_bound(program: Program, limits, points: int = 32000, curves_only: bool = False) -> float:
    """Sum over exact mode's smooth pieces plus the program's dwells (s); ``curves_only``: the
    pieces with a spline in them only, no dwells."""
    chains = smooth_chains(program)
    if curves_only:
        return sum(piece_bound(c, limits, points) for c in chains if is_curve(c))
    dwell = sum(item.seconds for item in program.items if isinstance(item, Dwell))
    return sum(piece_bound(c, limits, points) for c in chains) + dwell


def is_curve(chain: Chain) -> bool:
    """Whether a piece has a spline in it (the G5.2 curves of a program)."""
    return any(isinstance(s.seg, Spline) for s in chain.subs)
