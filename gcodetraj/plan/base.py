"""What every planner shares: its result, its counters, and the call it answers.

A planner is ``plan(program, config, progress=None) -> PlanResult``; api.py keeps the table
of planners keyed by ``compile --mode``. ``progress(done, total)`` reports planning units.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from typing import Protocol

import numpy as np

from gcodetraj.config import MachineConfig
from gcodetraj.geometry.base import Dwell, Program, Segment
from gcodetraj.trajectory import Trajectory, TrajectoryPiece

Progress = Callable[[int, int], None]


@dataclass
class PlanStats:
    """Counters every planner keeps; each planner's subclass adds its own solver counters."""

    pieces: int = 0  # what the planner planned: tube chords (coupled), smooth chains (exact)
    fallbacks: list = field(default_factory=list)  # {"line": .., "reason": ..}
    wall_s: float = 0.0

    def to_json(self) -> dict:
        return {k: v for k, v in asdict(self).items() if k != "wall_s"}


@dataclass
class PlanResult:
    trajectory: Trajectory
    stats: PlanStats


class Planner(Protocol):
    def __call__(self, program: Program, config: MachineConfig, progress: Progress | None = None) -> PlanResult: ...


def leading_dwells(program: Program, start: np.ndarray) -> list[TrajectoryPiece]:
    """G4 before the first move: held at the start point (later dwells follow their piece)."""
    out = []
    for item in program.items:
        if isinstance(item, Segment):
            break
        if isinstance(item, Dwell) and item.seconds > 0:
            out.append(TrajectoryPiece.dwell(start, item.seconds, item.line))
    return out
