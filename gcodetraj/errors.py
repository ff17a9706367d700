"""One error tree. Every user-facing error knows where it comes from.

The CLI prints ``str(error)``; the format is ``file:line:col: error: message`` followed by
the offending source line and a caret, as compilers do.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class SourceSpot:
    """A place in an input file: 1-based line and column, and the text of that line."""

    file: str
    line: int = 0
    col: int = 0
    text: str = ""


class GcodetrajError(Exception):
    """Base of every error the tool reports to a user (never shown as a traceback)."""

    exit_code = 1

    def __init__(self, message: str, spot: SourceSpot | None = None):
        super().__init__(message)
        self.message = message
        self.spot = spot

    def __reduce__(self):  # keep the spot when sent between processes (--jobs, Dask)
        return type(self), (self.message, self.spot)

    def __str__(self) -> str:
        if self.spot is None:
            return f"error: {self.message}"
        s = self.spot
        where = s.file if s.line <= 0 else f"{s.file}:{s.line}:{max(s.col, 1)}"
        out = f"{where}: error: {self.message}"
        if s.text:
            line = s.text.rstrip("\r\n")
            out += f"\n    {line}\n    {' ' * (max(s.col, 1) - 1)}^"
        return out


class GcodeSyntaxError(GcodetrajError):
    """The text is not RS274/NGC."""


class GcodeSemanticError(GcodetrajError):
    """Well-formed words that LinuxCNC would reject (missing or conflicting words, bad arcs)."""


class UnsupportedFeature(GcodetrajError):
    """Valid G-code that this tool does not handle (O-words, canned cycles, cutter comp ...)."""


class ConfigError(GcodetrajError):
    """Bad machine limits or options: names the quantity, the axis, the value and the range."""


class InfeasibleError(GcodetrajError):
    """No trajectory can satisfy the limits and tolerance here."""


class VerificationError(GcodetrajError):
    """A planned result failed the dense check; nothing was written."""


class ProgramErrors(GcodetrajError):
    """Every error found in one file, reported together."""

    def __init__(self, errors: list[GcodetrajError]):
        super().__init__(f"{len(errors)} error(s)")
        self.errors = errors

    def __reduce__(self):
        return type(self), (self.errors,)

    def __str__(self) -> str:
        return "\n".join(str(e) for e in self.errors)
