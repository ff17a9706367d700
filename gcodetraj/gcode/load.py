"""File -> Program: read (source.py), parse and interpret, with every error reported."""

from __future__ import annotations

import os

from gcodetraj.gcode.interpret import interpret
from gcodetraj.gcode.options import GcodeOptions
from gcodetraj.gcode.parse import parse_program
from gcodetraj.gcode.source import read_text
from gcodetraj.geometry.base import Program


def load_program(path, start=(0.0, 0.0, 0.0), options: GcodeOptions | None = None) -> Program:
    """Read, parse and interpret one G-code file; raises ProgramErrors with all its errors."""
    name = os.fspath(path)
    return interpret(parse_program(read_text(name), name), name, start, options)
