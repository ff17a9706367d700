"""The tool table, in LinuxCNC's format: one tool a line, ``T1 P1 Z1.5 D0.25 ;comment``.

T is the tool number, P its pocket, X Y Z the length offsets, D the diameter (the cutter
compensation radius is D/2), Q a lathe tool's orientation; A B C U V W, I J are read and
kept out of the way.
Values are in the table's units (mm unless told otherwise), stored here in mm.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass, field

from gcodetraj.errors import ConfigError, SourceSpot

_WORD = re.compile(r"\s*([A-Za-z])\s*([-+]?(?:\d+\.?\d*|\.\d+))")
TOOL_LETTERS = frozenset("TPXYZABCUVWDIJQ")
MAX_TOOL = 99999


@dataclass
class Tool:
    number: int
    pocket: int = 0
    offset: list = field(default_factory=lambda: [0.0, 0.0, 0.0])  # X Y Z, mm
    diameter: float = 0.0  # mm
    comment: str = ""
    orientation: int = 0  # Q: lathe tool orientation (0: a mill tool)


@dataclass
class ToolTable:
    tools: dict = field(default_factory=dict)  # number -> Tool
    source: str | None = None  # file it was read from; None: no table given

    def get(self, number: int) -> Tool | None:
        return self.tools.get(number)

    def entry(self, number: int) -> Tool:
        """The tool, made (zero offsets) if the table has none: G10 L1 may add tools."""
        tool = self.tools.get(number)
        if tool is None:
            tool = self.tools[number] = Tool(number, number)
        return tool


def read_tool_table(path, mm_per_unit: float = 1.0) -> ToolTable:
    """Read a LinuxCNC tool table; a bad line is a ConfigError naming file:line:col."""
    name = os.fspath(path)
    try:
        with open(name, encoding="utf-8") as f:
            text = f.read()
    except FileNotFoundError:
        raise ConfigError("no such tool table", SourceSpot(name)) from None
    except (OSError, UnicodeDecodeError) as e:
        raise ConfigError(f"cannot read the tool table: {e}", SourceSpot(name)) from None
    table = ToolTable(source=name)
    for number, line in enumerate(text.splitlines(), start=1):
        body, _, comment = line.partition(";")
        if not body.strip():
            continue
        words, pos = {}, 0
        while pos < len(body.rstrip()):
            m = _WORD.match(body, pos)
            spot = SourceSpot(name, number, pos + 1 + (len(body[pos:]) - len(body[pos:].lstrip())), line)
            if m is None:
                raise ConfigError("expected a tool table word such as T1, P1, Z1.5 or D0.25", spot)
            letter = m.group(1).upper()
            if letter not in TOOL_LETTERS:
                raise ConfigError(f"unknown tool table word {letter!r} (expected one of "
                                  "T P X Y Z A B C U V W D I J Q)", spot)
            if letter in words:
                raise ConfigError(f"{letter} given twice on one tool line", spot)
            words[letter] = float(m.group(2))
            pos = m.end()
        spot = SourceSpot(name, number, 1, line)
        t = words.get("T")
        if t is None or t != int(t) or not 0 <= t <= MAX_TOOL:
            raise ConfigError(f"a tool line needs T followed by a whole number 0..{MAX_TOOL}", spot)
        if int(t) in table.tools:
            raise ConfigError(f"tool T{int(t)} is listed twice", spot)
        table.tools[int(t)] = Tool(
            int(t), int(words.get("P", t)),
            [words.get(a, 0.0) * mm_per_unit for a in "XYZ"],
            words.get("D", 0.0) * mm_per_unit, comment.strip(), int(words.get("Q", 0)))
    return table
