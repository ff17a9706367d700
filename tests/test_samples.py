"""The sample programs in samples/ load into the segments they were designed as, joined end to end."""

from __future__ import annotations

from collections import Counter
from pathlib import Path

import numpy as np
import pytest

from gcodetraj.gcode.load import load_program

SAMPLES = Path(__file__).resolve().parents[1] / "samples"

L, A, S, R = "line", "arc", "spline", "rapid"

# kind of every segment in program order, as designed (see the header comments of each sample)
EXPECTED = {
    "tut.ngc": [R, L, L, L, A, S, A, S, A, L, L, L],
    "pocket.ngc": [R] + ([L, A] * 4 + [L]) * 2 + [L, A] * 4,
}
# where the first feed move starts (the end of the G0 from the origin)
FIRST_FEED_START = {"tut.ngc": (7.0, 0.0, 0.0), "pocket.ngc": (3.0, 0.0, 0.0)}


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_sample_segments(name):
    path = SAMPLES / name
    if not path.is_file():
        pytest.skip(f"{path} not present (tests run outside the source tree)")
    program = load_program(path)
    segments = program.segments
    kinds = [s.kind for s in segments]

    assert Counter(kinds) == Counter(EXPECTED[name]), f"{name}: kinds {Counter(kinds)}"
    assert kinds == EXPECTED[name], f"{name}: segment order {kinds}"

    np.testing.assert_allclose(segments[0].start, (0.0, 0.0, 0.0), atol=1e-9)
    np.testing.assert_allclose(segments[1].start, FIRST_FEED_START[name], atol=1e-9)
    for prev, nxt in zip(segments, segments[1:]):
        gap = float(np.max(np.abs(np.asarray(prev.end, float) - np.asarray(nxt.start, float))))
        assert gap <= 1e-9, f"{name}: line {prev.line} ends {prev.end}, line {nxt.line} starts {nxt.start}"


def test_pocket_loops_close():
    path = SAMPLES / "pocket.ngc"
    if not path.is_file():
        pytest.skip(f"{path} not present")
    seg = load_program(path).segments
    # three loops of 8 blocks: segments 1-8, 10-17, 19-26; 9 and 18 are the 1 mm steps in +Y
    for first, offset in ((1, 0.0), (10, 1.0), (19, 2.0)):
        np.testing.assert_allclose(seg[first].start, (3.0, offset, 0.0), atol=1e-9)
        np.testing.assert_allclose(seg[first + 7].end, (3.0, offset, 0.0), atol=1e-9)
    for step in (9, 18):
        assert seg[step].kind == L
        np.testing.assert_allclose(np.asarray(seg[step].end) - np.asarray(seg[step].start), (0.0, 1.0, 0.0), atol=1e-9)
