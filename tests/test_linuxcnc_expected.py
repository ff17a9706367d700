"""Our interpreter against LinuxCNC's own canonical output for its interpreter tests.

Every `expected` file under tests/interp and tests/ccomp of the corpus is compared, run with
the tool table and subroutine path its test uses (tests/linuxcnc_cases.py): the motions
(kind, end point, arc centre and rotation, within 1e-4 program units) and the messages of
(DEBUG,...) and (PRINT,...), which many of these tests use to print parameters. Tests that
need features this tool rejects are listed with the feature; for them we check that the
rejection is a clean UnsupportedFeature and that every motion before it matches LinuxCNC.
"""

from __future__ import annotations

import math
import re
import sys
from pathlib import Path

import pytest

from gcodetraj.errors import GcodeSemanticError, ProgramErrors, UnsupportedFeature
from gcodetraj.gcode.interpret import interpret
from gcodetraj.gcode.load import load_program, read_text
from gcodetraj.gcode.parse import ParsedProgram, parse_program
from gcodetraj.geometry.base import Segment

sys.path.insert(0, str(Path(__file__).parent))  # tests/ is not a package (importlib mode)
from linuxcnc_cases import (  # noqa: E402
    CALL,
    CORPUS,
    TESTS,
    canon_moves,
    cases,
    mismatches,
    options_for,
    rotation_of,
    without_zero_moves,
)

needs_corpus = pytest.mark.skipif(not TESTS.is_dir(), reason=f"shared corpus not found at {CORPUS} "
                                                          "(set GCODETRAJ_CORPUS)")

# ---- the cases --------------------------------------------------------------------------

# case -> (feature named in the rejection, motions matched before the rejected line)
UNSUPPORTED = {
    # rotary axes are out of scope (the issue leaves them out)
    "interp/unit-conversion": ("rotary/extra axis words (A)", 0),
    "interp/exists": ("rotary/extra axis words (A)", 0),  # A EXISTS[#<b>]: A0 on its first move
}
# left out, and why
LEFT_OUT = {
    "interp/g84/g18/g99": "LinuxCNC's G84 outside G17 feeds along the wrong axes (X to the "
                          "hole depth); its test records that; we tap along Y as its G81 does "
                          "(test_g84_in_g18_taps_along_y)",
}
# LinuxCNC rejects these; so must we, with its message
REJECTED = {"interp/nested-sub-error": "Nested subroutine definition"}

CASES = cases() if TESTS.is_dir() else {}


def _params():
    for name in sorted(CASES):
        if name in UNSUPPORTED:
            reason = f"needs {UNSUPPORTED[name][0]}, rejected as unsupported"
            yield pytest.param(name, marks=pytest.mark.xfail(reason=reason, raises=ProgramErrors,
                                                             strict=True), id=name)
        elif name not in REJECTED and name not in LEFT_OUT:
            yield pytest.param(name, id=name)


_MESSAGE = re.compile(r'^\s*(?:\d+\s+)?N\S*\s+MESSAGE\("(.*)"\)\s*$')


def canon_messages(path: Path) -> list[str]:
    """MESSAGE calls and the bare lines (PRINT output) of an `expected` file, blanks
    collapsed as the harness's awk did."""
    out = []
    for text in path.read_text().splitlines():
        m = _MESSAGE.match(text)
        if m:
            out.append(" ".join(m.group(1).split()))
        elif text.strip() and not CALL.match(text) and not re.match(r"^\s*(\d+\s+)?N\S*\s", text):
            out.append(" ".join(text.split()))
    return out


def message_mismatches(messages, expected: list[str], awked: bool) -> list[str]:
    ours = [" ".join(text.split()) for _, _, text in messages]
    out = []
    if len(ours) != len(expected):
        out.append(f"{len(ours)} messages, LinuxCNC has {len(expected)}")
    for i, (a, e) in enumerate(zip(ours, expected)):
        # the harness's awk dropped the first word of PRINT lines (they start with one)
        if a != e and not (awked and a.split(" ", 1)[-1] == e):
            out.append(f"message {i}: {a!r}, LinuxCNC {e!r}")
    return out


@needs_corpus
def test_cases_found():
    assert len(CASES) == 40
    assert set(UNSUPPORTED) | set(REJECTED) | set(LEFT_OUT) <= set(CASES)


@needs_corpus
@pytest.mark.parametrize("name", list(_params()))
def test_program_matches_linuxcnc(name):
    program, expected = CASES[name]
    loaded = load_program(program, options=options_for(program))
    if "USE_LENGTH_UNITS(" in expected.read_text():  # else a file of messages only
        assert mismatches(loaded.items, without_zero_moves(canon_moves(expected))) == []
    awked = not re.match(r"^\s*\d", expected.read_text())
    assert message_mismatches(loaded.messages, canon_messages(expected), awked) == []


@needs_corpus
@pytest.mark.parametrize("name", sorted(REJECTED))
def test_program_linuxcnc_rejects_is_rejected(name):
    program, _ = CASES[name]
    with pytest.raises(ProgramErrors) as info:
        load_program(program, options=options_for(program))
    first = info.value.errors[0]
    assert isinstance(first, GcodeSemanticError)
    assert first.message.startswith(REJECTED[name])
    assert first.spot.line > 0


@needs_corpus
@pytest.mark.parametrize("name", sorted(UNSUPPORTED))
def test_unsupported_rejected_cleanly(name):
    program, expected = CASES[name]
    feature, matched = UNSUPPORTED[name]
    options = options_for(program)
    with pytest.raises(ProgramErrors) as info:
        load_program(program, options=options)
    first = info.value.errors[0]
    assert isinstance(first, UnsupportedFeature)
    assert feature in first.message
    assert first.spot.line > 0
    if first.spot.file != str(program):
        return  # rejected inside a subroutine: the lines before it are not a prefix
    # everything before the rejected line is still LinuxCNC's path
    parsed = parse_program(read_text(program), str(program))
    before = ParsedProgram([b for b in parsed.blocks if b.line < first.spot.line], [])
    try:
        items = interpret(before, str(program), options=options).items
    except ProgramErrors:  # the prefix cuts an O-word block in two
        return
    reference = without_zero_moves(canon_moves(expected))[:matched]
    assert sum(isinstance(i, Segment) for i in items) == matched
    assert mismatches(items, reference) == []


@needs_corpus
def test_exists_matches_linuxcnc_but_for_its_a_word():
    """interp/exists is refused only for its A word (A EXISTS[#<b>], which is A0 in every
    call of LinuxCNC's output): without it, EXISTS[#99999] and EXISTS[##2] read as 0."""
    program, expected = CASES["interp/exists"]
    text = read_text(program)
    traverses = re.findall(r"STRAIGHT_TRAVERSE\((.*)\)", expected.read_text())
    assert "A EXISTS[#<b>]" in text and traverses
    assert all(call.split(", ")[3:] == ["0.0000"] * 3 for call in traverses)  # A B C stay 0
    items = interpret(parse_program(text.replace("A EXISTS[#<b>]", ""), str(program)),
                      str(program)).items
    assert mismatches(items, without_zero_moves(canon_moves(expected))) == []


@needs_corpus
def test_g84_in_g18_taps_along_y():
    program, _ = CASES["interp/g84/g18/g99"]
    feeds = [s for s in load_program(program).segments if s.kind == "line"]
    assert feeds and all(abs(s.end[0] - s.start[0]) < 1e-12 and abs(s.end[2] - s.start[2]) < 1e-12
                         and s.end[1] != s.start[1] for s in feeds)


def test_rotation_of_counts_started_turns():
    assert rotation_of(math.pi / 2) == 1
    assert rotation_of(-2 * math.pi) == -1
    assert rotation_of(2 * math.pi + 0.1) == 2
