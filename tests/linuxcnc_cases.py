"""LinuxCNC's interpreter tests in the shared corpus: where they are and how each is run.

A test folder holds one program, LinuxCNC's `expected` canonical output, and where the
test needs them a tool table `test.tbl` (run as `rs274 -t test.tbl`) or a `test.ini` whose
[RS274NGC] SUBROUTINE_PATH names the folder where `o<name> call` finds name.ngc.
"""

from __future__ import annotations

import configparser
import math
import os
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from gcodetraj.gcode.options import GcodeOptions
from gcodetraj.geometry.arc import PLANE_AXES
from gcodetraj.geometry.base import Segment

REPO = Path(__file__).resolve().parents[1]
CORPUS = Path(os.environ.get("GCODETRAJ_CORPUS", REPO.parent / "shared" / "corpus"))
TESTS = CORPUS / "linuxcnc" / "tests"


def options_for(program: Path) -> GcodeOptions:
    """The tool table and subroutine path LinuxCNC's harness gives this program. rs274 (the
    standalone interpreter) reads a tool table in inches, whatever the program's units."""
    folder = program.parent
    table = folder / "test.tbl"
    path: tuple[str, ...] = ()
    ini = folder / "test.ini"
    if ini.is_file():
        config = configparser.ConfigParser()
        config.read(ini)
        sub = config.get("RS274NGC", "SUBROUTINE_PATH", fallback=None)
        if sub:
            path = tuple(str(folder / p) for p in sub.split(":"))
    return GcodeOptions(tool_table=str(table) if table.is_file() else None,
                        tool_table_mm_per_unit=25.4, subroutine_path=path)


def cases() -> dict[str, tuple[Path, Path]]:
    """case name -> (program, expected) for every `expected` file."""
    out = {}
    for expected in sorted(TESTS.rglob("expected")):
        programs = sorted(expected.parent.glob("*.ngc"))
        if (expected.parent / "test.ngc").is_file():
            programs = [expected.parent / "test.ngc"]
        if len(programs) == 1:
            out[str(expected.parent.relative_to(TESTS))] = (programs[0], expected)
    for program in sorted((TESTS / "interp" / "good").glob("*.ngc")):
        expected = program.with_name(program.name + ".expected")
        if expected.exists():
            out[f"interp/good/{program.stem}"] = (program, expected)
    return out


# ---- LinuxCNC canonical output (src/emc/sai/saicanon.cc, four decimals) --------------------

CALL = re.compile(r"^\s*(?:\d+\s+)?N\S*\s+([A-Z_0-9]+)\((.*)\)\s*$")
_NUMBER = re.compile(r"-?\d+(?:\.\d+)?")
_PLANES = {"CANON_PLANE_XY": "G17", "CANON_PLANE_XZ": "G18", "CANON_PLANE_YZ": "G19"}
KINDS = {"STRAIGHT_TRAVERSE": "rapid", "STRAIGHT_FEED": "line", "ARC_FEED": "arc"}


@dataclass
class CanonMove:
    """One motion call, converted to machine mm (program values + offsets, times units)."""

    kind: str
    end: list[float]
    unit: float  # mm per program unit when the call was made
    center: list[float] | None = None  # on the normal axis: at the end point's level
    rotation: int | None = None
    plane: str = "G17"


def _numbers(args: str) -> list[float]:
    return [float(x) for x in _NUMBER.findall(args)]


def canon_moves(path: Path | str) -> list[CanonMove]:
    """The motion calls of an `expected` file. Positions there are in program coordinates
    and the units in force, so offsets and units are tracked from the calls before them."""
    unit, plane, rotation = 1.0, "G17", 0.0
    g5x = g92 = tool = (0.0, 0.0, 0.0)

    def machine(p):  # LinuxCNC: rotate(program + G92) about the G5x origin, + G5x + tool
        c, s = math.cos(math.radians(rotation)), math.sin(math.radians(rotation))
        x, y, z = (p[i] * unit + g92[i] for i in range(3))
        return [c * x - s * y + g5x[0] + tool[0], s * x + c * y + g5x[1] + tool[1],
                z + g5x[2] + tool[2]]

    moves = []
    text_of = path if isinstance(path, str) else path.read_text()
    for text in text_of.splitlines():
        m = CALL.match(text)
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
        elif name == "SET_XY_ROTATION":
            rotation = _numbers(args)[0]
        elif name == "SELECT_PLANE":
            plane = _PLANES[args.strip()]
        elif name in KINDS:
            v = _numbers(args)
            if name == "ARC_FEED":
                ia, ib, n = PLANE_AXES[plane]
                end, center = [0.0] * 3, [0.0] * 3
                end[ia], end[ib], center[ia], center[ib], end[n] = v[0], v[1], v[2], v[3], v[5]
                center[n] = v[5]  # ARC_FEED's centre lies at the end's level (emccanon.cc)
                center = machine(center)
                moves.append(CanonMove("arc", machine(end), unit, center, int(v[4]), plane))
            else:
                moves.append(CanonMove(KINDS[name], machine(v[:3]), unit))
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
            if s.plane != e.plane:
                out.append(f"{where}: plane {s.plane}, LinuxCNC {e.plane}")
            # the centres' offset across the arc's axis (in a rotated system the G18 and G19
            # planes turn with it: compare in the arc's own plane)
            offset = s.center - np.array(e.center)
            if np.abs(offset - (offset @ s.normal) * s.normal).max() > tol:
                out.append(f"{where}: centre {s.center.tolist()}, LinuxCNC {e.center}")
            if rotation_of(s.sweep) != e.rotation:
                out.append(f"{where}: rotation {rotation_of(s.sweep)}, LinuxCNC {e.rotation}")
    return out


