"""Our motions against LinuxCNC's own canonical output for its interpreter tests.

Every LinuxCNC test under tests/interp and tests/ccomp whose `expected` file holds motion
calls is compared: kind, end point, arc centre and rotation, within 1e-4 program units.
Tests that need features this tool rejects are listed with the feature; for them we check
that the rejection is a clean UnsupportedFeature and that every motion before the rejected
line still matches LinuxCNC.
"""

from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass
from pathlib import Path

import pytest

from gcodetraj.errors import ProgramErrors, UnsupportedFeature
from gcodetraj.gcode.interpret import interpret
from gcodetraj.gcode.load import load_program, read_text
from gcodetraj.gcode.parse import ParsedProgram, parse_program
from gcodetraj.geometry.arc import PLANE_AXES
from gcodetraj.geometry.base import Segment

REPO = Path(__file__).resolve().parents[1]
CORPUS = Path(os.environ.get("GCODETRAJ_CORPUS", REPO.parent / "shared" / "corpus"))
TESTS = CORPUS / "linuxcnc" / "tests"
needs_corpus = pytest.mark.skipif(not TESTS.is_dir(), reason=f"shared corpus not found at {CORPUS} "
                                                          "(set GCODETRAJ_CORPUS)")

# ---- LinuxCNC canonical output (src/emc/sai/saicanon.cc, four decimals) --------------------

_CALL = re.compile(r"^\s*(?:\d+\s+)?N\S*\s+([A-Z_0-9]+)\((.*)\)\s*$")
_NUMBER = re.compile(r"-?\d+(?:\.\d+)?")
_PLANES = {"CANON_PLANE_XY": "G17", "CANON_PLANE_XZ": "G18", "CANON_PLANE_YZ": "G19"}
KINDS = {"STRAIGHT_TRAVERSE": "rapid", "STRAIGHT_FEED": "line", "ARC_FEED": "arc"}


@dataclass
class CanonMove:
    """One motion call, converted to machine mm (program values + offsets, times units)."""

    kind: str
    end: list[float]
    unit: float  # mm per program unit when the call was made
    center: list[float] | None = None  # in-plane coordinates only (normal axis: nan)
    rotation: int | None = None
    plane: str = "G17"


def _numbers(args: str) -> list[float]:
    return [float(x) for x in _NUMBER.findall(args)]


def canon_moves(path: Path) -> list[CanonMove]:
    """The motion calls of an `expected` file. Positions there are in program coordinates
    and the units in force, so offsets and units are tracked from the calls before them."""
    unit, plane = 1.0, "G17"
    g5x = g92 = tool = (0.0, 0.0, 0.0)
    moves = []
    for text in path.read_text().splitlines():
        m = _CALL.match(text)
        if not m:
            continue
        name, args = m.groups()
        if name == "USE_LENGTH_UNITS":
            unit = 25.4 if "INCHES" in args else 1.0
        elif name == "SET_G5X_OFFSET":
            g5x = tuple(v * unit for v in _numbers(args)[1:4])
        elif name == "SET_G92_OFFSET":
            g92 = tuple(v * unit for v in _numbers(args)[:3])
        elif name == "USE_TOOL_LENGTH_OFFSET":
            tool = tuple(v * unit for v in _numbers(args)[:3])
        elif name == "SELECT_PLANE":
            plane = _PLANES[args.strip()]
        elif name in KINDS:
            v = _numbers(args)
            offset = [g5x[i] + g92[i] + tool[i] for i in range(3)]
            if name == "ARC_FEED":
                ia, ib, n = PLANE_AXES[plane]
                end, center = [0.0] * 3, [math.nan] * 3
                end[ia], end[ib], center[ia], center[ib], end[n] = v[0], v[1], v[2], v[3], v[5]
                moves.append(CanonMove(
                    "arc", [end[i] * unit + offset[i] for i in range(3)], unit,
                    [center[i] * unit + offset[i] for i in range(3)], int(v[4]), plane))
            else:
                end = [v[i] * unit + offset[i] for i in range(3)]
                moves.append(CanonMove(KINDS[name], end, unit))
    return moves


def without_zero_moves(moves: list[CanonMove], start=(0.0, 0.0, 0.0)) -> list[CanonMove]:
    """LinuxCNC emits straight moves to where the tool already is; the interpreter drops them."""
    out, pos = [], list(start)
    for mv in moves:
        if mv.kind != "arc" and max(abs(a - b) for a, b in zip(mv.end, pos)) < 1e-9:
            continue
        out.append(mv)
        pos = mv.end
    return out


def rotation_of(sweep: float) -> int:
    """LinuxCNC's ARC_FEED rotation: +-(number of started turns)."""
    turns = math.floor((abs(sweep) - 1e-9) / (2 * math.pi)) + 1
    return int(math.copysign(turns, sweep))


# ---- the cases --------------------------------------------------------------------------

# case -> (feature named in the rejection, motions matched before the rejected line)
UNSUPPORTED = {
    "interp/cam-nisley": ("cutter radius compensation (G42)", 2),
    "interp/crazy-paths": ("O-word control flow", 0),
    "interp/flowsnake": ("O-word control flow", 0),
    "interp/inside-corners": ("O-word control flow", 1),
    "interp/inverse-time-with-comp": ("O-word control flow", 0),
    "interp/unit-conversion": ("rotary/extra axis words (A)", 0),
    "ccomp/lathe-comp": ("cutter radius compensation (G41)", 9),
    "ccomp/mill-g90g91g92": ("cutter radius compensation (G41)", 9),
    "ccomp/mill-line-arc-entry": ("cutter radius compensation (G41)", 11),
    "ccomp/mill-zchanges": ("cutter radius compensation (G41)", 2),
}


def _cases() -> dict:
    """case name -> (program, expected), for every test whose output has motion calls."""
    out = {}
    for expected in sorted(TESTS.glob("*/*/expected")):
        programs = sorted(expected.parent.glob("*.ngc"))
        if len(programs) == 1:
            out[f"{expected.parent.parent.name}/{expected.parent.name}"] = (programs[0], expected)
    for program in sorted((TESTS / "interp" / "good").glob("*.ngc")):
        expected = program.with_name(program.name + ".expected")
        if expected.exists():
            out[f"interp/good/{program.stem}"] = (program, expected)
    return {name: paths for name, paths in out.items() if canon_moves(paths[1])}


CASES = _cases()


def _params():
    for name in sorted(CASES):
        if name in UNSUPPORTED:
            reason = f"needs {UNSUPPORTED[name][0]}, rejected as unsupported"
            yield pytest.param(name, marks=pytest.mark.xfail(reason=reason, raises=ProgramErrors,
                                                             strict=True), id=name)
        else:
            yield pytest.param(name, id=name)


def mismatches(items, expected) -> list[str]:
    segs = [s for s in items if isinstance(s, Segment)]
    out = []
    if len(segs) != len(expected):
        out.append(f"{len(segs)} motions, LinuxCNC has {len(expected)}")
    for i, (s, e) in enumerate(zip(segs, expected)):
        tol = 1e-4 * e.unit
        where = f"motion {i} (line {s.line})"
        if s.kind != e.kind:
            out.append(f"{where}: {s.kind}, LinuxCNC {e.kind}")
            continue
        if max(abs(a - b) for a, b in zip(s.end, e.end)) > tol:
            out.append(f"{where}: end {s.end.tolist()}, LinuxCNC {e.end}")
        if e.kind == "arc":
            ia, ib, _ = PLANE_AXES[e.plane]
            if s.plane != e.plane:
                out.append(f"{where}: plane {s.plane}, LinuxCNC {e.plane}")
            if max(abs(s.center[ia] - e.center[ia]), abs(s.center[ib] - e.center[ib])) > tol:
                out.append(f"{where}: centre {s.center.tolist()}, LinuxCNC {e.center}")
            if rotation_of(s.sweep) != e.rotation:
                out.append(f"{where}: rotation {rotation_of(s.sweep)}, LinuxCNC {e.rotation}")
    return out


@needs_corpus
def test_cases_found():
    assert len(CASES) == 16
    assert set(UNSUPPORTED) <= set(CASES)


@needs_corpus
@pytest.mark.parametrize("name", list(_params()))
def test_motions_match_linuxcnc(name):
    program, expected = CASES[name]
    items = load_program(program).items
    assert mismatches(items, without_zero_moves(canon_moves(expected))) == []


@needs_corpus
@pytest.mark.parametrize("name", sorted(UNSUPPORTED))
def test_unsupported_rejected_cleanly(name):
    program, expected = CASES[name]
    feature, matched = UNSUPPORTED[name]
    with pytest.raises(ProgramErrors) as info:
        load_program(program)
    first = info.value.errors[0]
    assert isinstance(first, UnsupportedFeature)
    assert feature in first.message
    assert first.spot.file == str(program) and first.spot.line > 0
    # everything before the rejected line is still LinuxCNC's path
    parsed = parse_program(read_text(program), str(program))
    before = ParsedProgram([b for b in parsed.blocks if b.line < first.spot.line], [])
    items = interpret(before, str(program)).items
    reference = without_zero_moves(canon_moves(expected))[:matched]
    assert sum(isinstance(i, Segment) for i in items) == matched
    assert mismatches(items, reference) == []


def test_rotation_of_counts_started_turns():
    assert rotation_of(math.pi / 2) == 1
    assert rotation_of(-2 * math.pi) == -1
    assert rotation_of(2 * math.pi + 0.1) == 2
