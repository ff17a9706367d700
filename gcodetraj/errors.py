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


def located(spot: SourceSpot | None, kind: str, message: str) -> str:
    """``file:line:col: KIND: message``, then the source line and a caret under the column."""
    if spot is None:
        return f"{kind}: {message}"
    where = spot.file if spot.line <= 0 else f"{spot.file}:{spot.line}:{max(spot.col, 1)}"
    out = f"{where}: {kind}: {message}"
    if spot.text:
        line = spot.text.rstrip("\r\n")
        out += f"\n    {line}\n    {' ' * (max(spot.col, 1) - 1)}^"
    return out


class _Located:
    """A message with the place it is about, printed as ``file:line:col: KIND: message``."""

    kind = "error"

    def __init__(self, message: str, spot: SourceSpot | None = None):
        super().__init__(message)
        self.message = message
        self.spot = spot

    def __reduce__(self):  # keep the spot when sent between processes (--jobs, Dask)
        return type(self), (self.message, self.spot)

    def __str__(self) -> str:
        return located(self.spot, self.kind, self.message)


class GcodetrajWarning(_Located, UserWarning):
    """Something the user should know that does not stop the job; raised with ``warnings.warn``."""

    kind = "warning"


class GcodetrajError(_Located, Exception):
    """Base of every error the tool reports to a user (never shown as a traceback)."""

    exit_code = 1


class GcodeSyntaxError(GcodetrajError):
    """The text is not RS274/NGC."""


class GcodeSemanticError(GcodetrajError):
    """Well-formed words that LinuxCNC would reject (missing or conflicting words, bad arcs)."""


class UnsupportedFeature(GcodetrajError):
    """Valid G-code that this tool does not handle (O-words, canned cycles, cutter comp ...)."""


class ConfigError(GcodetrajError):
    """Bad machine limits or options: names the quantity, the axis, the value and the range."""


class UsageError(ConfigError):
    """A bad value on the command line (a flag): exit code 2, like every usage error."""

    exit_code = 2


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
