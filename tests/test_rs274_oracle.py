"""LinuxCNC's own interpreter as a second oracle: `rs274 -g -t TOOLS PROGRAM` prints the
canonical calls for any program (Debian's linuxcnc-uspace; .ci/run installs it when it can).

Compared: the motions (kind, end point, arc centre and turns, within canon's 4 printed
decimals) of generated programs (random canned cycles, random O-word nests) and of every
corpus program both interpreters accept. A program LinuxCNC runs and we refuse must name a
feature we do not support yet (UNSUPPORTED_YET); the tier skips when rs274 is absent.
"""

from __future__ import annotations

import random
import re
import shutil
import subprocess
import sys
from collections import Counter
from pathlib import Path

import numpy as np
import pytest

from gcodetraj.errors import ProgramErrors, UnsupportedFeature
from gcodetraj.gcode.interpret import interpret
from gcodetraj.gcode.load import load_program
from gcodetraj.gcode.options import GcodeOptions
from gcodetraj.gcode.parse import parse_program

sys.path.insert(0, str(Path(__file__).parent))  # tests/ is not a package (importlib mode)
from linuxcnc_cases import CORPUS, canon_moves, mismatches, options_for, without_zero_moves  # noqa: E402
from program_gen import (  # noqa: E402
    comp_program,
    cycle_program,
    oword_program,
    polar_program,
    rotated_arc_program,
)

RS274 = shutil.which("rs274")
needs_rs274 = pytest.mark.skipif(RS274 is None, reason="rs274 (LinuxCNC, package linuxcnc-uspace) "
                                                       "not installed")
# rs274's built-in tool table has non-zero lengths; programs without their own get zeros
ZERO_TOOLS = "".join(f"T{t} P{t} Z0 D0\n" for t in range(100))
# what we refuse and LinuxCNC runs: features not supported yet (rotary axes are out of scope)
UNSUPPORTED_YET = ("rotary/extra axis words", "G6.2 NURBS")
# known differences, and why
KNOWN = {
    "linuxcnc/tests/interp/g84/g18/g99/g18-g99-g84.ngc": "LinuxCNC's G84 outside G17 feeds along "
                                                         "the wrong axes (see test_linuxcnc_expected)",
}
_NAIVECAM = re.compile(r"SET_NAIVECAM_TOLERANCE\((?!0\.0000\))")
END_ONLY = "File ended with no percent sign or program end"


def rs274(program: Path, tools: Path) -> tuple[bool, str]:
    """(accepted, canonical output). A missing M2 only is accepted: the calls before it stand."""
    run = subprocess.run([RS274, "-g", "-t", str(tools), str(program)], capture_output=True,
                         text=True, timeout=120, stdin=subprocess.DEVNULL, cwd=program.parent)
    return run.returncode == 0 or END_ONLY in run.stderr, run.stdout


@pytest.fixture(scope="module")
def zero_tools(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("tools") / "zero.tbl"
    path.write_text(ZERO_TOOLS)
    return path


def _compare_text(text: str, tmp_path: Path, tools: Path) -> list[str]:
    program = tmp_path / "p.ngc"
    program.write_text(text)
    accepted, out = rs274(program, tools)
    assert accepted, f"rs274 refused the generated program:\n{text}"
    ours = interpret(parse_program(text, str(program)), str(program))
    return mismatches(ours.items, without_zero_moves(canon_moves(out)))


@needs_rs274
@pytest.mark.parametrize("seed", range(40))
def test_random_canned_cycles_match_rs274(seed, tmp_path, zero_tools):
    text = cycle_program(random.Random(seed))
    assert _compare_text(text, tmp_path, zero_tools) == [], text


@needs_rs274
@pytest.mark.parametrize("seed", range(40))
def test_random_oword_nests_match_rs274(seed, tmp_path, zero_tools):
    text = oword_program(random.Random(1000 + seed), jumps=())
    assert _compare_text(text, tmp_path, zero_tools) == [], text


@needs_rs274
@pytest.mark.parametrize("seed", range(60))
def test_random_polar_programs_match_rs274(seed, tmp_path, zero_tools):
    text = polar_program(random.Random(3000 + seed))
    assert _compare_text(text, tmp_path, zero_tools) == [], text


@needs_rs274
@pytest.mark.parametrize("seed", range(40))
def test_random_rotated_g18_g19_arcs_match_rs274(seed, tmp_path, zero_tools):
    """rs274 prints arcs in program coordinates; canon_moves turns them with the system, as
    LinuxCNC's canon turns the plane's axes. Between its ends each arc stays on its circle."""
    text = rotated_arc_program(random.Random(4000 + seed))
    assert _compare_text(text, tmp_path, zero_tools) == [], text
    for arc in (s for s in interpret(parse_program(text, "p.ngc"), "p.ngc").segments
                if s.kind == "arc"):
        u = np.linspace(0.0, 1.0, 9)
        offset = arc.at(u) - arc.center
        across = offset - np.outer(offset @ arc.normal, arc.normal)
        radius = np.linalg.norm(across, axis=1)
        assert np.allclose(radius, np.linspace(radius[0], radius[-1], 9), atol=1e-9), text
        assert np.allclose(arc.at([0.0, 1.0]), [arc.start, arc.end], atol=1e-9), text


# polar-coordinate errors rs274 2.9 words as the corpus's LinuxCNC does (2.9 has no G17-only rule)
POLAR_ERRORS = ["G1 F1 X1 @1 ^30", "G1 F1 @2", "G91 G1 F1 @1", "G91 G1 F1 ^10", "G92 @1",
                "G10 L2 P1 @1", "G52 @1", "G28 @1", "G53 G0 @1 ^3", "@1", "G80 @1",
                "G0 X1 Y1\nG2 F1 @1 ^180 R1", "G0 X1 F1\nG91 G81 R1 Z-1 ^10\nG80 G90 G0 X0\nG81 ^10"]


@needs_rs274
@pytest.mark.parametrize("text", POLAR_ERRORS)
def test_polar_errors_match_rs274(text, tmp_path, zero_tools):
    program = tmp_path / "p.ngc"
    program.write_text(text + "\nM2\n")
    run = subprocess.run([RS274, "-g", "-t", str(zero_tools), str(program)], capture_output=True,
                         text=True, timeout=60, stdin=subprocess.DEVNULL, check=False)
    with pytest.raises(ProgramErrors) as info:
        interpret(parse_program(text, str(program)), str(program))
    first = info.value.errors[0]
    assert run.returncode != 0 and first.message in run.stderr, f"{first}\n{run.stderr}"
    assert first.spot.line == text.count("\n") + 1


@needs_rs274
@pytest.mark.parametrize("seed", range(60))
def test_random_compensated_paths_match_rs274(seed, tmp_path, zero_tools):
    """Both accept the path and move alike, or both refuse it with the same message."""
    text = comp_program(random.Random(2000 + seed))
    program = tmp_path / "p.ngc"
    program.write_text(text)
    run = subprocess.run([RS274, "-g", "-t", str(zero_tools), str(program)], capture_output=True,
                         text=True, timeout=60, stdin=subprocess.DEVNULL)
    try:
        ours = interpret(parse_program(text, str(program)), str(program))
    except ProgramErrors as e:
        assert run.returncode != 0, f"we refuse what rs274 runs: {e.errors[0]}\n{text}"
        assert e.errors[0].message.split(" (")[0] in run.stderr, f"{e.errors[0]}\n{run.stderr}"
        return
    assert run.returncode == 0, f"rs274 refuses what we run: {run.stderr}\n{text}"
    assert mismatches(ours.items, without_zero_moves(canon_moves(run.stdout))) == [], text


def _corpus_programs() -> list[Path]:
    if not CORPUS.is_dir():
        return []
    found = sorted(p for p in CORPUS.rglob("*") if p.suffix in (".ngc", ".nc", ".gcode"))
    # rs274 2.9 reads no INI: the tests that need SUBROUTINE_PATH are left to the expected files
    return [p for p in found if not (p.parent / "test.ini").is_file()
            and p.parent.name != "subs"]


@needs_rs274
@pytest.mark.skipif(not CORPUS.is_dir(), reason="shared corpus not found (set GCODETRAJ_CORPUS)")
def test_corpus_against_rs274(zero_tools):
    outcomes: Counter = Counter()
    problems = []
    for path in _corpus_programs():
        if str(path.relative_to(CORPUS)) in KNOWN:
            outcomes["known difference"] += 1
            continue
        options = options_for(path)
        tools = Path(options.tool_table) if options.tool_table else zero_tools
        accepted, out = rs274(path, tools)
        try:
            program = load_program(path, options=GcodeOptions(tool_table=options.tool_table,
                                   tool_table_mm_per_unit=options.tool_table_mm_per_unit))
        except ProgramErrors as e:
            first = e.errors[0]
            if not accepted:
                outcomes["both refuse"] += 1
            elif isinstance(first, UnsupportedFeature) and any(f in first.message
                                                               for f in UNSUPPORTED_YET):
                outcomes["refused by us: " + first.message.split(": ", 1)[1]] += 1
            else:
                problems.append(f"{path}: LinuxCNC runs it, we refuse: {first}")
            continue
        if not accepted:
            outcomes["refused by rs274 2.9 only"] += 1  # its NURBS reader is older
            continue
        if any(s.kind == "spline" for s in program.segments):
            outcomes["both accept (splines: canon prints no geometry)"] += 1
            continue
        wrong = mismatches(program.items, without_zero_moves(canon_moves(out)))
        if wrong and _NAIVECAM.search(out):
            # rs274's canon merges nearly collinear moves under G64 Q (naive CAM tolerance)
            outcomes["both accept, rs274 merged moves under G64 Q"] += 1
            continue
        if wrong:
            problems.append(f"{path}: {wrong[:3]}")
        outcomes["both accept, motions match" if not wrong else "mismatch"] += 1
    print("\nrs274 differential over the corpus:")
    for outcome, n in sorted(outcomes.items(), key=lambda kv: -kv[1]):
        print(f"  {n:4d}  {outcome}")
    assert problems == [], "\n".join(problems)
