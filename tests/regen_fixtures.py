"""Regenerate golden files on purpose: ``python tests/regen_fixtures.py STAGE [STAGE ...]``.

Each stage turns every ``tests/fixtures/<stage>/*.ngc`` into the JSON-able data that is
stored beside it as ``*.expected.json``; tests/test_<stage>.py compares against it exactly
(the stages are deterministic, so numbers need no tolerance). To add a stage, write a
function ``Path -> {section: [item, ...]}`` and put it in STAGES.
"""

from __future__ import annotations

import json
import math
import sys
from collections.abc import Callable
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
if __name__ == "__main__":  # run as a script: import the package from this checkout
    sys.path.insert(0, str(REPO))

from gcodetraj.errors import ProgramErrors  # noqa: E402
from gcodetraj.gcode.expr import Expr  # noqa: E402
from gcodetraj.gcode.interpret import interpret  # noqa: E402
from gcodetraj.gcode.parse import RawBlock, parse_program  # noqa: E402
from gcodetraj.geometry.base import Segment  # noqa: E402
from gcodetraj.geometry.records import item_record  # noqa: E402

FIXTURES = REPO / "tests" / "fixtures"


def read_source(path: Path) -> str:
    """The text of a fixture as the loader decodes a program."""
    return path.read_bytes().decode("utf-8", errors="replace")


def value_json(value: float | Expr) -> float | dict:
    return {"expr": str(value)} if isinstance(value, Expr) else value


def block_json(block: RawBlock) -> dict:
    """The block's fields, leaving out those at their defaults."""
    out: dict = {"line": block.line, "text": block.text}
    if block.block_delete:
        out["block_delete"] = True
    if block.line_number is not None:
        out["line_number"] = block.line_number
    if block.words:
        out["words"] = [[w.letter, value_json(w.value), w.col] for w in block.words]
    if block.assignments:
        out["assignments"] = [[a.target, value_json(a.value), a.col] for a in block.assignments]
    if block.comments:
        out["comments"] = block.comments
    if block.o_word is not None:
        out["o_word"] = block.o_word
    if block.percent:
        out["percent"] = True
    return out


def parse_stage(path: Path) -> dict:
    parsed = parse_program(read_source(path), path.name)
    return {
        "blocks": [block_json(b) for b in parsed.blocks],
        "errors": [
            {"line": e.spot.line, "col": e.spot.col, "message": e.message} for e in parsed.errors
        ],
    }


def item_json(item) -> dict:
    """The record ``gcodetraj parse`` prints, plus each move's feed (mm/s) and path control."""
    out = item_record(item)
    if isinstance(item, Segment):
        c = item.control
        out["feed"] = None if math.isinf(item.feed) else item.feed
        out["control"] = [c.mode.value, c.p, c.q]
    return out


def interpret_stage(path: Path) -> dict:
    """The program's items, or, if it has errors, every error."""
    try:
        program = interpret(parse_program(read_source(path), path.name), path.name)
    except ProgramErrors as e:
        return {"items": [], "errors": [
            {"line": x.spot.line, "col": x.spot.col, "kind": type(x).__name__, "message": x.message}
            for x in e.errors]}
    return {"items": [item_json(item) for item in program.items], "errors": []}


STAGES: dict[str, Callable[[Path], dict[str, list]]] = {
    "parse": parse_stage,
    "interpret": interpret_stage,
}


def expected_path(source: Path) -> Path:
    return source.with_suffix(".expected.json")


def inputs(stage: str) -> list[Path]:
    return sorted((FIXTURES / stage).glob("*.ngc"))


def dump(data: dict[str, list]) -> str:
    """JSON with one list item a line, so that a changed fixture gives a small diff."""
    parts = []
    for key, items in data.items():
        rows = ",\n".join("  " + json.dumps(item, ensure_ascii=False) for item in items)
        parts.append(f" {json.dumps(key)}: [\n{rows}\n ]" if items else f" {json.dumps(key)}: []")
    return "{\n" + ",\n".join(parts) + "\n}\n"


def regenerate(stage: str) -> list[Path]:
    written = []
    for source in inputs(stage):
        target = expected_path(source)
        target.write_text(dump(STAGES[stage](source)), encoding="utf-8")
        written.append(target)
    return written


def main(argv: list[str]) -> int:
    unknown = [s for s in argv if s not in STAGES]
    if not argv or unknown:
        print(f"usage: python tests/regen_fixtures.py STAGE...  (stages: {', '.join(STAGES)})",
              file=sys.stderr)
        return 2
    for stage in argv:
        for target in regenerate(stage):
            print(f"wrote {target.relative_to(REPO)}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
