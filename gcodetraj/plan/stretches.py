"""Coupled mode never slower than exact mode: each stretch between two rests planned both ways.

Coupled mode comes to rest only where the program demands it (a stop, a dwell, a G61 corner, the
end); exact mode (plan/exact.py) also stops wherever the path is less than C2, so a coupled
stretch from one rest to the next is a run of whole exact chains. Both plans of a stretch start
and end at rest at the same programmed points and keep every guarantee (exact mode stays on the
programmed path, so within any tolerance), so either may be played there: the faster is kept.

Exact mode is solved only where it can win. A chain from rest to rest of length L takes at least
L / V + V / A (2 sqrt(L / A) if L < V^2 / A), with V the largest path speed the limits and its
feeds allow (|vmax| over the axes) and A = |amax|, the largest path acceleration; a stretch whose
bounds add up to its coupled time or more is left alone (dense CAM code, where every tiny move
is an exact chain of its own), and the solves stop once the chains planned so far plus the
bounds of the rest reach it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from gcodetraj.config import MachineConfig
from gcodetraj.geometry.base import Program
from gcodetraj.plan.exact import ExactStats, plan_chain
from gcodetraj.plan.exact_path import Chain, Ease, SmoothPath, smooth_chains

MATCH = 1e-6  # mm: a chain ends where the stretch comes to rest


@dataclass(frozen=True)
class Stretch:
    """Coupled pieces [first, end) from one rest to the next (a dwell held at its end included)."""

    first: int
    end: int
    line: int  # source line of its last motion
    point: np.ndarray  # where it comes to rest
    duration: float


def rest_to_rest_bound(length: float, speed: float, accel: float) -> float:
    """Least time over ``length`` from rest to rest with path speed <= speed, |accel| <= accel."""
    if length >= speed * speed / accel:
        return length / speed + speed / accel
    return 2.0 * math.sqrt(length / accel)


def _groups(chains: list[Chain], stretches: list[Stretch]) -> list[list[Chain]]:
    """The exact chains of each stretch, in order; [] from the first stretch that finds no end."""
    out: list[list[Chain]] = []
    i = 0
    for s in stretches:
        group: list[Chain] = []
        while i < len(chains):
            c = chains[i]
            i += 1
            group.append(c)
            last = c.subs[-1]
            if last.seg.line == s.line and last.u1 == 1.0 \
                    and np.linalg.norm(last.seg.at(np.array([1.0]))[0] - s.point) <= MATCH:
                break
        else:
            return out + [[] for _ in stretches[len(out):]]
        out.append(group)
    return out


def faster_of_both(program: Program, config: MachineConfig, pieces: list, stretches: list[Stretch],
                   stats) -> list:
    """The coupled trajectory pieces with each stretch that exact mode runs faster replaced by
    exact mode's pieces; exact solves are counted in ``stats.lp_solves``."""
    v, a, j = config.limits.arrays()
    speed, accel = float(np.linalg.norm(v)), float(np.linalg.norm(a))
    exact = ExactStats()
    solved: dict = {}
    out: list = []
    done = 0
    for s, group in zip(stretches, _groups(smooth_chains(program), stretches)):
        if not group:
            continue
        bounds = []
        for c in group:
            feed = max(sub.seg.feed for sub in c.subs)
            length = SmoothPath(c, Ease(0.5)).length
            bounds.append(rest_to_rest_bound(length, min(speed, feed), accel) + c.dwell_after)
        left = sum(bounds)
        if left >= s.duration:
            continue
        planned, total, fallbacks = [], 0.0, len(exact.fallbacks)
        for c, bound in zip(group, bounds):
            left -= bound
            new = plan_chain(c, (v, a, j), "hull", config.planner.exact_spans, exact, program.file, solved)
            planned.extend(new)
            total += sum(p.duration for p in new)
            if total + left >= s.duration:
                break
        else:
            out.extend(pieces[done:s.first])
            out.extend(planned)
            done = s.end
            stats.fallbacks.extend(exact.fallbacks[fallbacks:])
    stats.lp_solves += exact.lp_solves
    return out + pieces[done:]
