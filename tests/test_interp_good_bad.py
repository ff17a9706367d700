"""LinuxCNC's tests/interp/good programs load; tests/interp/bad programs are rejected at their
last line (or the line LinuxCNC names, ERROR_LINE) with the message LinuxCNC gives, quoted on
their first line after ';' (or in parentheses, for the EXISTS[] tests, which are syntax errors
we word ourselves)."""

from __future__ import annotations

import math
import os
from pathlib import Path

import pytest

from gcodetraj.errors import GcodeSemanticError, GcodeSyntaxError, ProgramErrors
from gcodetraj.gcode.load import load_program
from gcodetraj.geometry.arc import Arc

REPO = Path(__file__).resolve().parents[1]
CORPUS = Path(os.environ.get("GCODETRAJ_CORPUS", REPO.parent / "shared" / "corpus"))
INTERP = CORPUS / "linuxcnc" / "tests" / "interp"
GOOD = sorted((INTERP / "good").glob("*.ngc"))
BAD = sorted((INTERP / "bad").glob("*.ngc"))
needs_corpus = pytest.mark.skipif(
    not INTERP.is_dir(), reason=f"shared corpus not found at {CORPUS} (set GCODETRAJ_CORPUS)")


# the line LinuxCNC stops at, where it is not the last one
ERROR_LINE = {"nested": 6, "exists-1": 2, "exists-3": 3, "exists-5": 2}
# rejected as syntax errors, in our words (LinuxCNC's are "Expected # reading parameter" ...)
OUR_WORDS = {"exists-1": "expected a parameter such as #<name> after '['",
             "exists-3": "parameter number must be an integer from 1 to 5601",
             "exists-5": "expected a parameter number or <name> after '#'"}


def _last_line(path: Path) -> int:
    lines = path.read_text().splitlines()
    return max(i for i, text in enumerate(lines, 1) if text.strip() and text.strip() != "%")


@needs_corpus
def test_all_cases_present():
    assert len(GOOD) == 6 and len(BAD) == 16


@needs_corpus
@pytest.mark.parametrize("path", GOOD, ids=lambda p: p.stem)
def test_good_program_loads(path):
    program = load_program(path)
    (arc,) = program.segments  # the G0 to the origin moves nowhere
    metric = "metric" in path.name
    unit = 1.0 if metric else 25.4
    size = path.name.split(".")[1]
    end_x = {"small": 5, "medium": 200, "big": 600}[size] * (10 if metric else 1)
    assert isinstance(arc, Arc) and arc.sweep < 0  # G2: clockwise
    assert arc.start.tolist() == [0.0, 0.0, 0.0]
    assert arc.end.tolist() == pytest.approx([end_x * unit, 0.0, 0.0], abs=1e-9)
    assert math.isclose(abs(arc.sweep), math.pi, rel_tol=1e-2)  # about half a turn
    assert arc.feed == pytest.approx(unit / 60.0)  # F1 per minute


@needs_corpus
@pytest.mark.parametrize("path", BAD, ids=lambda p: p.stem)
def test_bad_program_rejected_like_linuxcnc(path):
    expected = OUR_WORDS.get(path.stem, path.read_text().splitlines()[0].lstrip(";").strip())
    with pytest.raises(ProgramErrors) as info:
        load_program(path)
    (error,) = info.value.errors
    assert isinstance(error, GcodeSemanticError | GcodeSyntaxError)
    assert error.message.startswith(expected)
    line = ERROR_LINE.get(path.stem, _last_line(path))
    assert (error.spot.file, error.spot.line) == (str(path), line)
    assert str(error).startswith(f"{path}:{line}:{error.spot.col}: error: {expected}")
