"""Coupled mode never slower than exact mode: each stretch between two rests planned both ways.

Coupled mode comes to rest only where the program demands it (a stop, a dwell, a G61 corner, the
end); exact mode (plan/exact.py) also stops wherever the path is less than C2, so a coupled
stretch from one rest to the next is a run of whole exact chains. Both plans of a stretch start
and end at rest at the same programmed points and keep every guarantee (exact mode stays on the
programmed path, so within any tolerance), so either may be played there: the faster is kept.

Exact mode is solved only where it can win, by a lower bound of each chain's time from rest to
rest: a straight chain is a 1-D motion with the per-axis limits projected on its direction, so
no motion beats the jerk-limited S-curve there; any other chain of length L takes at least
L / V + V / A (2 sqrt(L / A) if L < V^2 / A), with V its highest feed or |vmax| (the norm over
the axes), and on a circle of radius R also sqrt(A R), and A = |amax|. A stretch whose bounds
add up to the time to beat is left alone (dense CAM code, where every tiny move is an exact
chain of its own), and the solves stop once the chains planned so far plus the bounds of the
rest reach it. Chains once solved are kept, so a stretch is never solved twice.
"""

from __future__ import annotations

import math

import numpy as np

from gcodetraj.config import MachineConfig
from gcodetraj.errors import GcodetrajError
from gcodetraj.geometry.arc import Arc
from gcodetraj.geometry.base import Program
from gcodetraj.numerics import CHECK_SLACK
from gcodetraj.plan import reference
from gcodetraj.plan.exact import ExactStats, plan_chain
from gcodetraj.plan.exact_path import Chain, Ease, SmoothPath, smooth_chains

MATCH = 1e-6  # mm: a chain ends where the stretch comes to rest


def rest_to_rest_bound(length: float, speed: float, accel: float) -> float:
    """Least time over ``length`` from rest to rest with path speed <= speed, |accel| <= accel."""
    if length >= speed * speed / accel:
        return length / speed + speed / accel
    return 2.0 * math.sqrt(length / accel)


def _groups(chains: list[Chain], ends: list[tuple[int, np.ndarray]]) -> list[list[Chain]]:
    """The exact chains of each stretch, in order; [] from the first stretch that finds no end."""
    out: list[list[Chain]] = []
    i = 0
    for line, point in ends:
        group: list[Chain] = []
        while i < len(chains):
            c = chains[i]
            i += 1
            group.append(c)
            last = c.subs[-1]
            if last.seg.line == line and last.u1 == 1.0 \
                    and np.linalg.norm(last.seg.at(np.array([1.0]))[0] - point) <= MATCH:
                break
        else:
            return out + [[] for _ in ends[len(out):]]
        out.append(group)
    return out


def chain_bound(chain: Chain, v: np.ndarray, a: np.ndarray, j: np.ndarray) -> float:
    """A lower bound of exact mode's time for the chain from rest to rest, with its dwell."""
    feed = max(s.seg.feed for s in chain.subs)
    length = SmoothPath(chain, Ease(0.5)).length
    segs = [s.seg for s in chain.subs]
    if all(s.kind in ("line", "rapid") for s in segs):  # joined C2, so collinear: one direction
        d = segs[0].end - segs[0].start
        d = d / np.linalg.norm(d)
        cap = min(reference.axis_caps(d, v), feed)
        least = reference.rest_to_rest_time(length, cap, reference.axis_caps(d, a), reference.axis_caps(d, j))
        return least * (1.0 - CHECK_SLACK) + chain.dwell_after  # the profile's bisection: rounding only
    speed, accel = min(float(np.linalg.norm(v)), feed), float(np.linalg.norm(a))
    if all(isinstance(s, Arc) and s.dr == 0.0 and s.h == 0.0 for s in segs):  # v^2 / R <= |a|
        speed = min(speed, math.sqrt(accel * min(s.r0 for s in segs)))
    return rest_to_rest_bound(length, speed, accel) + chain.dwell_after


class ExactRun:
    """Exact mode's plan of one stretch between rests (its chains, in order), solved chain by
    chain on demand. Each stretch has its own cache of equal problems, so a stretch gets the
    same plan whether it is planned alone (on a worker) or in a whole program."""

    def __init__(self, chains: list[Chain], limits, spans: int | None, file: str):
        self.chains, self.limits, self.spans, self.file = chains, limits, spans, file
        self.bounds = [chain_bound(c, *limits) for c in chains]
        self.planned: dict[int, list] = {}  # chain -> its pieces
        self.stats = ExactStats()
        self.solved: dict = {}  # exact mode's cache of equal problems

    def faster_than(self, time: float) -> list | None:
        """Exact mode's pieces of the stretch if they take less than ``time``, else None. The
        chains with the largest bounds are solved first: their excess over the bound is the
        largest, so a stretch exact mode loses is given up after the fewest solves."""
        chains, bounds, planned = self.chains, self.bounds, self.planned
        order = sorted(range(len(chains)), key=lambda c: -bounds[c])
        left = sum(bounds[c] for c in order if c not in planned)
        total = sum(p.duration for c in planned for p in planned[c])
        if not chains or total + left >= time:
            return None
        for c in order:
            if c in planned:
                continue
            try:
                planned[c] = plan_chain(chains[c], self.limits, "hull", self.spans, self.stats, self.file, self.solved)
            except (GcodetrajError, ValueError):  # no exact plan here (unbounded derivatives): coupled stays
                self.chains = []
                return None
            total += sum(p.duration for p in planned[c])
            left -= bounds[c]
            if total + left >= time:
                return None
        return [p for c in range(len(chains)) for p in planned[c]]


def exact_runs(program: Program, config: MachineConfig, ends: list[tuple[int, np.ndarray]]) -> list[ExactRun]:
    """Exact mode's stretches ending at ``ends`` (source line of the last motion, the point of
    rest); a stretch whose chains cannot be matched to its end has none (coupled stays)."""
    limits = config.limits.to_limits()
    return [ExactRun(group, limits, config.planner.exact_spans, program.file)
            for group in _groups(smooth_chains(program), ends)]
