"""A G-code file's bytes -> text, with every way that can fail reported cleanly."""

from __future__ import annotations

import os
import warnings

from gcodetraj.errors import GcodetrajError, GcodetrajWarning, SourceSpot

# Windows CAM systems save comments such as "(Fräser Ø6)" in their code page. G-code words are
# ASCII, so a non-UTF-8 byte can only sit in a comment: read such a file as Windows-1252, or as
# Latin-1 where a byte is undefined in 1252 (every byte is defined there), and warn once.
FALLBACK_ENCODINGS = ("cp1252", "latin-1")


def read_text(path) -> str:
    """The file as text; unreadable or binary input is a clean GcodetrajError. UTF-8 (with or
    without a BOM) is read as it is; anything else as Windows-1252 / Latin-1, with a warning."""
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
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as e:
        bad = e.start
    for encoding in FALLBACK_ENCODINGS:
        try:
            text = data.decode(encoding)
            break
        except UnicodeDecodeError:
            continue
    line = data.count(b"\n", 0, bad) + 1
    col = bad - (data.rfind(b"\n", 0, bad) + 1) + 1
    label = {"cp1252": "Windows-1252", "latin-1": "Latin-1"}[encoding]
    warnings.warn(GcodetrajWarning(f"not UTF-8 (byte 0x{data[bad]:02x}): read as {label}, which matters only "
                                   "inside comments; save the file as UTF-8 to silence this",
                                   SourceSpot(name, line, col, text.splitlines()[line - 1])), stacklevel=2)
    return text
