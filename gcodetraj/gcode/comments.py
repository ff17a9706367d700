"""Comments that are commands in LinuxCNC (convert_comment, interp_convert.cc).

(MSG,text) is shown as it is; (DEBUG,text) and (PRINT,text) with #parameters replaced by
their values (%lf, or %d / %f / %.Nf given before them). They are kept as messages. The
(LOG...) and (PROBEOPEN...) family writes files on a real LinuxCNC: reported, never done.
"""

from __future__ import annotations

import re

_EXPANDED = ("debug,", "print,")
_FILE_WRITERS = ("logopen,", "logappend,", "logclose", "log,", "probeopen", "probeclose")
_PARAM = re.compile(r"#(?:(\d+)|<([^>]*)>)|%(d|f|\.(\d)f)")


def run_comments(interp, raw, file: str) -> None:
    for comment in raw.comments:
        text = comment.lstrip()
        head = text[:10].lower()
        if head.startswith("msg,"):
            interp.messages.append((file, raw.line, text[4:]))
        elif head.startswith(_EXPANDED):
            interp.messages.append((file, raw.line, expand(interp, text[6:])))
        elif head.startswith(_FILE_WRITERS):
            command = text.split(",", 1)[0].upper()
            interp.note(raw.line, f"({command},...) ignored: it writes a file on LinuxCNC, "
                                  "gcodetraj reads and writes nothing a program names", file)


def expand(interp, text: str) -> str:
    """#12 and #<name> replaced by their values, as LinuxCNC's convert_param_comment."""
    out, fmt, pos = [], "%f", 0
    for m in _PARAM.finditer(text):
        out.append(text[pos:m.start()])
        pos = m.end()
        number, name, style, digits = m.groups()
        if style is not None:
            fmt = {"d": "%.0f", "f": "%.4f"}.get(style) or f"%.{digits}f"
            continue
        key = int(number) if number is not None else name.replace(" ", "").lower()
        if isinstance(key, str) and key not in interp.params:
            out.append("######")
            continue
        value = interp.params.get(key, 0.0)
        out.append(fmt % (0.0 if abs(value) < 1e-12 else value))  # no "-0.000000" from rounding
    out.append(text[pos:])
    return "".join(out)
