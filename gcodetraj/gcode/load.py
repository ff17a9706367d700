"""File -> Program: read the bytes, decode, parse and interpret, with every error reported."""

from __future__ import annotations

import os

from gcodetraj.errors import GcodetrajError, SourceSpot
from gcodetraj.gcode.interpret import interpret
from gcodetraj.gcode.options import GcodeOptions
from gcodetraj.gcode.parse import parse_program
from gcodetraj.geometry.base import Program


def read_text(path) -> str:
    """The file as text; unreadable, binary or non-UTF-8 input is a clean GcodetrajError."""
    name = os.fspath(path)
    try:
        with open(name, "rb") as f:
            data = f.read()
    except IsADirectoryError:
        raise GcodetrajError("is a directory, not a G-code file", SourceSpot(name)) from None
    except FileNotFoundError:
        raise GcodetrajError("no such file", SourceSpot(name)) from None
    except OSError as e:
        raise GcodetrajError(f"cannot read the file: {e.strerror or e}", SourceSpot(name)) from None
    if b"\0" in data:
        line = data.count(b"\n", 0, data.index(b"\0")) + 1
        raise GcodetrajError("binary data (a NUL byte), not G-code text", SourceSpot(name, line))
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as e:
        line = data.count(b"\n", 0, e.start) + 1
        col = e.start - (data.rfind(b"\n", 0, e.start) + 1) + 1
        raise GcodetrajError(f"not UTF-8 text (byte 0x{data[e.start]:02x})",
                             SourceSpot(name, line, col)) from None
    return text


def load_program(path, start=(0.0, 0.0, 0.0), options: GcodeOptions | None = None) -> Program:
    """Read, parse and interpret one G-code file; raises ProgramErrors with all its errors."""
    name = os.fspath(path)
    return interpret(parse_program(read_text(name), name), name, start, options)
