"""LinuxCNC's interpreter tests in the shared corpus: where they are and how each is run.

A test folder holds one program, LinuxCNC's `expected` canonical output, and where the
test needs them a tool table `test.tbl` (run as `rs274 -t test.tbl`) or a `test.ini` whose
[RS274NGC] SUBROUTINE_PATH names the folder where `o<name> call` finds name.ngc.
"""

from __future__ import annotations

import configparser
import os
import re
from pathlib import Path

from gcodetraj.gcode.options import GcodeOptions

REPO = Path(__file__).resolve().parents[1]
CORPUS = Path(os.environ.get("GCODETRAJ_CORPUS", REPO.parent / "shared" / "corpus"))
TESTS = CORPUS / "linuxcnc" / "tests"


def options_for(program: Path) -> GcodeOptions:
    """The tool table and subroutine path LinuxCNC's harness gives this program. rs274 reads
    a tool table in the program's units, so an inch program gets an inch table."""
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
    inch = re.search(r"^\s*g\s*20", program.read_text(errors="replace"), re.I | re.M)
    return GcodeOptions(tool_table=str(table) if table.is_file() else None,
                        tool_table_mm_per_unit=25.4 if inch else 1.0, subroutine_path=path)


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
