"""Coupled mode never slower than exact mode: each stretch between two rests planned both ways.

Coupled mode comes to rest only where the program demands it (a stop, a dwell, a G61 corner, the
end); exact mode (plan/exact.py) also stops wherever the path is less than C2, so a coupled
stretch from one rest to the next is a run of whole exact chains. Both plans of a stretch start
and end at rest at the same programmed points and keep every guarantee (exact mode stays on the
programmed path, so within any tolerance), so either may be played there: the faster is kept.

Exact mode is solved only where it can win. A chain from rest to rest of length L takes at least
L / V + V / A (2 sqrt(L / A) if L < V^2 / A), with V the largest path speed the limits and its
feeds allow (|vmax| over the axes) and A = |amax|, the largest path acceleration; a stretch whose
bounds add up to the time to beat is left alone (dense CAM code, where every tiny move is an
exact chain of its own), and the solves stop once the chains planned so far plus the bounds of
the rest reach it. Chains once solved are kept, so a stretch is never solved twice.
"""

from __future__ import annotations

import math

import numpy as np

from gcodetraj.config import MachineConfig
from gcodetraj.geometry.base import Program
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


class ExactStretches:
    """Exact mode's plans of the stretches that end at ``ends`` (source line of the last motion,
    the point of rest), solved chain by chain on demand."""

    def __init__(self, program: Program, config: MachineConfig, ends: list[tuple[int, np.ndarray]]):
        self.program, self.spans = program, config.planner.exact_spans
        self.limits = config.limits.arrays()
        speed, accel = float(np.linalg.norm(self.limits[0])), float(np.linalg.norm(self.limits[1]))
        self.groups = _groups(smooth_chains(program), ends)
        self.bounds = [[rest_to_rest_bound(SmoothPath(c, Ease(0.5)).length,
                                           min(speed, max(s.seg.feed for s in c.subs)), accel) + c.dwell_after
                        for c in group] for group in self.groups]
        self.planned: list[list[list]] = [[] for _ in self.groups]  # per stretch, per chain solved
        self.fallbacks: list[list] = [[] for _ in self.groups]  # exact mode's, per stretch
        self.stats = ExactStats()
        self.solved: dict = {}  # exact mode's cache of equal problems

    def faster_than(self, i: int, time: float) -> list | None:
        """Exact mode's pieces of stretch i if they take less than ``time``, else None."""
        group, bounds, planned = self.groups[i], self.bounds[i], self.planned[i]
        if not group:
            return None
        total = sum(p.duration for chain in planned for p in chain)
        if total + sum(bounds[len(planned):]) >= time:
            return None
        for c in group[len(planned):]:
            before = len(self.stats.fallbacks)
            planned.append(plan_chain(c, self.limits, "hull", self.spans, self.stats, self.program.file, self.solved))
            self.fallbacks[i].extend(self.stats.fallbacks[before:])
            total += sum(p.duration for p in planned[-1])
            if total + sum(bounds[len(planned):]) >= time:
                return None
        return [p for chain in planned for p in chain]
