"""Coupled mode is never slower than exact mode: a stretch exact mode runs faster is taken from it."""

from __future__ import annotations

from functools import cache
from pathlib import Path

import pytest

from gcodetraj.config import MachineConfig
from gcodetraj.emit.sample import sample
from gcodetraj.gcode.load import load_program
from gcodetraj.plan import stretches
from gcodetraj.plan.coupled import plan_coupled
from gcodetraj.plan.exact import ExactStats, plan_chain, plan_exact
from gcodetraj.plan.exact_path import smooth_chains
from gcodetraj.plan.exact_time import PathPiece

SAMPLES = Path(__file__).resolve().parents[1] / "samples"
NAMES = ("tut.ngc", "pocket.ngc", "star.ngc", "sshape.ngc", "gemini.ngc")


def config(tol: float) -> MachineConfig:
    return MachineConfig.model_validate({"limits": {"vmax": [80.0] * 3, "amax": [500.0] * 3, "jmax": [10000.0] * 3},
                                         "planner": {"tolerance": tol}})


@cache
def exact_time(name: str) -> float:  # exact mode does not depend on the tolerance
    return plan_exact(load_program(str(SAMPLES / name)), config(0.2)).trajectory.duration


@pytest.mark.parametrize("tol", [0.2, 0.01, 0.001])
@pytest.mark.parametrize("name", NAMES)
def test_coupled_is_not_slower_than_exact_on_the_samples(name, tol):
    coupled = plan_coupled(load_program(str(SAMPLES / name)), config(tol)).trajectory.duration
    assert coupled <= exact_time(name) * (1 + 1e-12)


def test_without_the_comparison_the_star_is_slower(monkeypatch):
    """The check can fail: coupled chords alone run the star's spline slower at 0.01 mm (2.92 s
    against exact mode's 2.36 s; 5.10 s before the duration step)."""
    monkeypatch.setattr(stretches.ExactRun, "faster_than", lambda self, time: None)
    coupled = plan_coupled(load_program(str(SAMPLES / "star.ngc")), config(0.01)).trajectory.duration
    assert coupled > 1.15 * exact_time("star.ngc")


def test_a_stretch_between_stops_is_replaced_alone(tmp_path):
    """Three stretches split by a dwell and an M0: exact mode wins on the smooth spline one only,
    and the table still starts and ends at rest and holds the dwell."""
    path = tmp_path / "mixed.ngc"
    path.write_text("G21 G90 G17\nG1 X10 F3000\nG1 X10 Y10\nG4 P0.5\n"
                    "G5 I0 J20 P-20 Q0 X40 Y10\nM0\nG1 X40 Y0\nG1 X30 Y0\nM2\n")
    program = load_program(str(path))
    res = plan_coupled(program, config(0.001))
    kinds = [isinstance(p, PathPiece) for p in res.trajectory.pieces]
    assert any(kinds) and not all(kinds)
    tab = sample(res.trajectory, 0.001)
    assert abs(tab.v[0]).max() < 1e-9 and abs(tab.v[-1]).max() < 1e-9
    held = [p for p in res.trajectory.pieces if not isinstance(p, PathPiece) and p.duration == 0.5]
    assert len(held) == 1
    assert res.trajectory.duration <= plan_exact(program, config(0.001)).trajectory.duration * (1 + 1e-12)


def test_rest_to_rest_bound_is_the_analytic_time():
    # long move: cruise at 100 for 1 - 100/500 of it; short move: triangle profile
    assert stretches.rest_to_rest_bound(100.0, 100.0, 500.0) == pytest.approx(1.2)
    assert stretches.rest_to_rest_bound(5.0, 100.0, 500.0) == pytest.approx(0.2)


@pytest.mark.parametrize("name", ("tut.ngc", "pocket.ngc", "star.ngc"))
def test_chain_bounds_are_below_exact_mode(name):
    """The bounds that decide whether exact mode is solved at all never exceed what it takes."""
    program = load_program(str(SAMPLES / name))
    v, a, j = config(0.2).limits.to_limits()
    exact = ExactStats()
    for chain in smooth_chains(program):
        bound = stretches.chain_bound(chain, v, a, j)
        took = sum(p.duration for p in plan_chain(chain, (v, a, j), "hull", None, exact, program.file, {}))
        assert 0.0 < bound <= took


def test_a_coupled_plan_that_cannot_win_is_given_up_early(monkeypatch, rolling_horizon_only):
    """tut.ngc at 0.001 mm: exact mode wins its long middle run (between the reversals). The
    rolling horizon stops once its time so far plus EXACT_FIRST of the reference for the rest
    reaches exact mode's, with the same plan as planning to the end, and a fraction of its LPs."""
    from gcodetraj.plan import coupled

    program = load_program(str(SAMPLES / "tut.ngc"))
    early = plan_coupled(program, config(0.001))
    real = coupled._rolling_horizon
    monkeypatch.setattr(coupled, "_rolling_horizon",
                        lambda run, hz, progress, give_up=None, budget=None: real(run, hz, progress, None, budget))
    full = plan_coupled(program, config(0.001))
    assert early.trajectory.duration == full.trajectory.duration <= exact_time("tut.ngc")
    assert 0 < early.stats.lp_solves < 0.5 * full.stats.lp_solves
