"""Every program of the shared corpus loads, or is rejected cleanly.

A rejection is either an UnsupportedFeature naming the feature, or, for the programs listed
in REJECTED, the error LinuxCNC itself gives them. Nothing crashes. Run with -s to see the
counts (ok / unsupported by feature / rejected).
"""

from __future__ import annotations

import os
import re
import sys
from collections import Counter
from pathlib import Path

import numpy as np
import pytest

from gcodetraj.errors import GcodetrajError, ProgramErrors, UnsupportedFeature
from gcodetraj.gcode.load import load_program

sys.path.insert(0, str(Path(__file__).parent))  # tests/ is not a package (importlib mode)
from linuxcnc_cases import options_for  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
CORPUS = Path(os.environ.get("GCODETRAJ_CORPUS", REPO.parent / "shared" / "corpus"))
PROGRAMS = sorted(p for p in CORPUS.rglob("*") if p.suffix in (".ngc", ".nc", ".gcode")) \
    if CORPUS.is_dir() else []
needs_corpus = pytest.mark.skipif(not PROGRAMS, reason=f"shared corpus not found at {CORPUS} "
                                                       "(set GCODETRAJ_CORPUS)")

_UGS = "cam/winder__Universal-G-Code-Sender/ugs-core/test/resources/gcode/fixtures/arc/"
_TP = "linuxcnc/tests/trajectory-planner/circular-arcs/nc_files/diagnostic/"
# programs LinuxCNC rejects too, with the (start of the) message it gives
REJECTED = {
    "cam/Kommotion__Senior-Design/script/gcode_examples/example1.gcode":
        "Cannot do g1 with zero feed rate",  # no F word in the whole program
    "cam/cncjs__cncjs/examples/gcode/full-circle-without-xyz.gcode":
        "R i j k words all missing for arc",  # X.75 left in modal G2
    _UGS + "Helix.input.nc": "Cannot make arc with zero feed rate",
    _UGS + "outArc/Helix.parsed_output.nc": "Cannot do g1 with zero feed rate",
    _UGS + "outArcCoarse/Helix.parsed_output.nc": "Cannot do g1 with zero feed rate",
    # a post snippet that moves Z before any motion mode (LinuxCNC starts in G80)
    _UGS + "circle_test.input.nc": "Cannot use axis values without a g code that uses them",
    _UGS + "outArc/circle_test.parsed_output.nc": "Cannot use axis values without a g code",
    _UGS + "outArcCoarse/circle_test.parsed_output.nc": "Cannot use axis values without a g code",
    "linuxcnc/nc_files/nurbs/G5/Curva_Stella #1=1_G5.ngc": "Unknown g code used: G2.2",
    _TP + "bad_spirals_1.ngc": "Radius to end of arc differs from radius to start",
    _TP + "spiral_aggressive.ngc": "Radius to end of arc differs from radius to start",
    **{f"linuxcnc/tests/interp/bad/{p.name}": p.read_text().splitlines()[0].lstrip(";").strip()
       for p in (CORPUS / "linuxcnc" / "tests" / "interp" / "bad").glob("*.ngc")},
    "linuxcnc/tests/interp/nested-sub-error/test.ngc": "Nested subroutine definition",
    "linuxcnc/tests/interp/nested-sub-error/subs/nested.ngc": "Nested subroutine definition",
}
# LinuxCNC rejects these too, in other words than ours (syntax errors we word ourselves)
REJECTED_IN_OUR_WORDS = {f"linuxcnc/tests/interp/bad/exists-{n}.ngc" for n in (1, 3, 5)}
# programs we refuse that LinuxCNC runs (not for an unsupported feature), and why
KNOWN_DIFFERENCES: dict[str, str] = {}

OUTCOMES: dict[str, str] = {}


def feature_of(error: UnsupportedFeature) -> str:
    return re.sub(r"^unsupported feature: | \(.*\)$", "", error.message)


@needs_corpus
@pytest.mark.parametrize("path", PROGRAMS, ids=lambda p: str(p.relative_to(CORPUS)))
def test_program_loads_or_is_rejected_cleanly(path):
    name = str(path.relative_to(CORPUS))
    try:
        program = load_program(path, options=options_for(path))
    except ProgramErrors as e:
        assert e.errors and all(isinstance(x, GcodetrajError) and x.spot for x in e.errors)
        other = [x for x in e.errors if not isinstance(x, UnsupportedFeature)]
        if not other:
            assert name not in REJECTED
            OUTCOMES[name] = "unsupported: " + feature_of(e.errors[0])
            return
        if name in REJECTED_IN_OUR_WORDS or name in KNOWN_DIFFERENCES:
            OUTCOMES[name] = "rejected as by LinuxCNC" if name in REJECTED_IN_OUR_WORDS else \
                "refused, LinuxCNC runs it"
            return
        assert name in REJECTED, f"unexpected error: {other[0]}"
        assert other[0].message.startswith(REJECTED[name])
        assert other[0].spot.line > 0
        OUTCOMES[name] = "rejected as by LinuxCNC"
        return
    assert name not in REJECTED, "LinuxCNC rejects this program"
    assert program.items, "a program without any item"
    OUTCOMES[name] = "ok"


@needs_corpus
def test_counts():
    """Summary of the runs above (when the whole file runs)."""
    if len(OUTCOMES) < len(PROGRAMS):
        pytest.skip("run the whole file for the counts")
    counts = Counter(OUTCOMES.values())
    print("\ncorpus:", len(PROGRAMS), "programs")
    for outcome, n in sorted(counts.items(), key=lambda kv: (-kv[1], kv[0])):
        print(f"  {n:3d}  {outcome}")
    assert counts["ok"] >= 112
    # left: G6.2 NURBS, and A B C axis words (interp/exists sets A to EXISTS[#<b>], i.e. 0)
    assert sum(n for k, n in counts.items() if k.startswith("unsupported")) == 3


@needs_corpus
@pytest.mark.parametrize("flavour", ["outArcCoarse", "outArc"])
@pytest.mark.parametrize("name", ["G17_G2_one_arc", "G18_G3_one_arc", "G19_G2_one_arc", "arc_feed"])
def test_ugs_arc_linearisations_lie_on_our_arcs(name, flavour):
    """Universal G-code Sender's own linearisation of these arcs (another program's reading of
    G17/G18/G19 directions and helices): every point it emits lies on our arcs."""
    arcs = [s for s in load_program(CORPUS / _UGS / f"{name}.input.nc").segments
            if s.kind == "arc"]
    points = np.array([s.end for s in
                       load_program(CORPUS / _UGS / flavour / f"{name}.parsed_output.nc").segments])
    assert len(points) > 5 * len(arcs) > 0
    gap = np.min([a.distance(points) for a in arcs], axis=0)
    assert gap.max() < 1e-8  # the outputs carry nine decimals
    assert np.allclose(points[-1], arcs[-1].end, atol=1e-8)
