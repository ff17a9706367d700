"""LinuxCNC's modal groups and the rules for which words may share a block.

G codes are kept as integers ten times their number (G5.2 -> 52, G59.3 -> 593). The checks
follow rs274ngc's read_items, enhance_block and check_items (interp_read.cc,
interp_internal.cc, interp_check.cc), with their messages.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from gcodetraj.errors import GcodeSemanticError, GcodetrajError, UnsupportedFeature
from gcodetraj.gcode.codes import CANNED_CYCLES, g_name

# group numbers as in rs274ngc's block->g_modes / m_modes
G_GROUPS = {
    **dict.fromkeys((40, 100, 280, 281, 300, 301, 520, 530, 920, 921, 922, 923, 53), 0),
    **dict.fromkeys((0, 10, 20, 30, 50, 51, 52, 62, 330, 331, 382, 383, 384, 385, 730, 740,
                     760, 700, 710, 711, 712, 720, 721, 722,
                     800, 810, 820, 830, 840, 850, 860, 870, 880, 890), 1),
    **dict.fromkeys((170, 180, 190, 171, 181, 191), 2),
    **dict.fromkeys((900, 910), 3),
    **dict.fromkeys((901, 911), 4),
    **dict.fromkeys((930, 940, 950), 5),
    **dict.fromkeys((200, 210), 6),
    **dict.fromkeys((400, 410, 411, 420, 421), 7),
    **dict.fromkeys((430, 431, 432, 490), 8),
    **dict.fromkeys((980, 990), 10),
    **dict.fromkeys((540, 550, 560, 570, 580, 590, 591, 592, 593), 12),
    **dict.fromkeys((610, 611, 640), 13),
    **dict.fromkeys((960, 970), 14),
    **dict.fromkeys((70, 80), 15),
}

G_BY_VALUE = {code / 10: code for code in G_GROUPS}  # exact values, read without rounding

UNSUPPORTED_G = {
    62: "G6.2 NURBS",
    70: "lathe diameter mode",
    171: "UVW planes", 181: "UVW planes", 191: "UVW planes",
    330: "spindle-synchronised motion", 331: "rigid tapping",
    382: "probing", 383: "probing", 384: "probing", 385: "probing",
    432: "additional tool length offset",
    700: "lathe finishing cycle", 710: "lathe roughing cycles", 711: "lathe roughing cycles",
    712: "lathe roughing cycles", 720: "lathe roughing cycles", 721: "lathe roughing cycles",
    722: "lathe roughing cycles", 760: "threading cycle",
    880: "boring with a manual retract, which a setpoint table cannot hold",
    950: "feed per revolution",
}

M_GROUPS = {
    **dict.fromkeys((0, 1, 2, 30, 60), 4),
    **dict.fromkeys((6, 61), 6),
    **dict.fromkeys((3, 4, 5, 19), 7),
    **dict.fromkeys((7, 8, 9), 8),
    **dict.fromkeys((48, 49, 50, 51, 52, 53), 9),
    **dict.fromkeys((62, 63, 64, 65, 66, 67, 68), 5),
    **dict.fromkeys((70, 71, 72, 73), 10),
    **dict.fromkeys(range(100, 200), 10),
    98: 4, 99: 4,
}
UNSUPPORTED_M = {
    19: "spindle orientation",
    **dict.fromkeys((50, 51, 52, 53), "override control"),
    **dict.fromkeys((62, 63, 64, 65, 66, 67, 68), "digital/analog I/O"),
    **dict.fromkeys((70, 71, 72, 73), "modal state save/restore"),
}
MAX_M_CODES = 4
INTEGER_TOLERANCE = 1e-4  # read_integer_value

AXES = "XYZ"
OTHER_AXES = "ABCUVW"
PROBES = (382, 383, 384, 385)
# G codes whose block axis words belong to them rather than to a motion
AXIS_COVETING = (100, 280, 300, 520, 920)
# words this tool does not handle at all
UNSUPPORTED_WORDS = {"E": "E words", "$": "spindle selection"}
POLAR = "@^"  # polar distance and angle (gcode/polar.py)


class BlockError(Exception):
    """A problem with one block; the interpreter turns it into a located GcodetrajError."""

    def __init__(self, message: str, col: int = 0, kind: type[GcodetrajError] = GcodeSemanticError):
        super().__init__(message)
        self.message = message
        self.col = col
        self.kind = kind


def unsupported(feature: str, col: int = 0) -> BlockError:
    return BlockError(f"unsupported feature: {feature}", col, UnsupportedFeature)


@dataclass(slots=True)
class Block:
    """One line's words, evaluated and sorted by modal group."""

    line: int
    first_col: int = 1
    g: dict = field(default_factory=dict)  # group -> (code, col)
    m: dict = field(default_factory=dict)  # group -> (code, col)
    words: dict = field(default_factory=dict)  # letter -> (value, col)
    motion: int | None = None  # the motion this block performs (rs274ngc's motion_to_be)
    unsupported: BlockError | None = None  # the first unsupported code or word read
    extra_axis: str | None = None  # an A B C U V W word, if any
    polar: bool = False  # an @ or ^ word (polar coordinates)

    def has(self, letter: str) -> bool:
        return letter in self.words

    def value(self, letter: str, default=None):
        w = self.words.get(letter)
        return default if w is None else w[0]

    def col(self, letter: str) -> int:
        w = self.words.get(letter)
        return self.first_col if w is None else w[1]

    def g_col(self, group: int) -> int:
        g = self.g.get(group)
        return self.first_col if g is None else g[1]


# letters any value of which may be stored without further reading checks
PLAIN_LETTERS = frozenset("XYZIJKRPQ")
# G codes that need no reading checks beyond their group being free
PLAIN_G_GROUPS = {code: group for code, group in G_GROUPS.items()
                  if code not in UNSUPPORTED_G and code != 800}


def sort_words(block: Block, letter: str, value: float, col: int) -> None:
    """Place one evaluated word; rejects unknown codes and repeated words (read_items)."""
    if letter == "G":
        code = G_BY_VALUE.get(value)
        if code is None:
            code = round(value * 10.0)
            if abs(value * 10.0 - code) > 0.001:
                raise BlockError(f"G code out of range: G{value:g}", col)
        group = G_GROUPS.get(code)
        if group is None:
            raise BlockError(f"Unknown g code used: G{value:g}", col)
        previous = block.g.get(group)
        if previous is not None and code != 800 and previous[0] != 800:
            raise BlockError("Two g codes used from same modal group", col)
        if code != 800 or previous is None:  # G80 next to another motion is ignored
            block.g[group] = (code, col)
        if code in UNSUPPORTED_G and block.unsupported is None:
            block.unsupported = unsupported(f"{UNSUPPORTED_G[code]} ({g_name(code)})", col)
    elif letter == "M":
        code = round(value)
        if abs(value - code) > INTEGER_TOLERANCE:
            raise BlockError("Non integer value for integer", col)
        if code < 0:
            raise BlockError("Negative m code used", col)
        if code > 199:
            raise BlockError(f"M code greater than 199: M{code}", col)
        group = M_GROUPS.get(code)
        if group is None:
            raise BlockError(f"Unknown m code used: M{code}", col)
        if group in block.m:
            raise BlockError("Two m codes used from same modal group", col)
        if len(block.m) == MAX_M_CODES:
            raise BlockError("Too many m codes on line", col)
        block.m[group] = (code, col)
        if code in UNSUPPORTED_M and block.unsupported is None:
            block.unsupported = unsupported(f"{UNSUPPORTED_M[code]} (M{code})", col)
    elif letter in POLAR:  # LinuxCNC takes the last of repeated polar words
        block.words[letter] = (value, col)
        block.polar = True
    else:
        if letter in block.words:
            raise BlockError(f"Multiple {letter.lower()} words on one line", col)
        if value < 0.0 and letter in "FSTL":
            kind = {"F": "f word", "S": "spindle speed", "T": "tool id", "L": "l word"}[letter]
            raise BlockError(f"Negative {kind} used", col)
        if letter in "LH":
            if abs(value - round(value)) > INTEGER_TOLERANCE:
                raise BlockError("Non integer value for integer", col)
            value = float(round(value))
        block.words[letter] = (value, col)
        if letter in UNSUPPORTED_WORDS and block.unsupported is None:
            block.unsupported = unsupported(f"{UNSUPPORTED_WORDS[letter]} ({letter})", col)
        elif letter in OTHER_AXES and block.extra_axis is None:
            block.extra_axis = letter


def reject_unsupported(block: Block, motion_mode: int | None = None) -> None:
    """Valid G-code this tool does not handle: a clean UnsupportedFeature, checked first.
    Offsets for extra axes (G10, G92, G52) are accepted and ignored."""
    if block.unsupported is not None:
        raise block.unsupported
    if block.extra_axis is not None and block.g.get(0, (None,))[0] not in (100, 920, 520):
        letter = block.extra_axis
        motion = block.g.get(1, (motion_mode,))[0]
        if letter in "ABC" and motion in CANNED_CYCLES:
            raise BlockError(f"Cannot put a{'n' if letter == 'A' else ''} {letter.lower()} in "
                             "canned cycle", block.col(letter))
        raise unsupported(f"rotary/extra axis words ({letter})", block.col(letter))


def decide_motion(block: Block, motion_mode: int | None) -> None:
    """Which motion the block performs, and the axis-word rules (enhance_block); a modal
    continuation of an unsupported motion is unsupported too."""
    words = block.words
    axes = "X" in words or "Y" in words or "Z" in words or block.extra_axis is not None
    has_axes = axes or block.polar
    mode0 = block.g.get(0, (None,))[0]
    covets = mode0 in AXIS_COVETING or (8 in block.g and block.g[8][0] == 431)  # G43.1
    mode1 = block.g.get(1)
    if mode1 is not None:
        code, col = mode1
        if code == 800:
            if has_axes and not covets:
                raise BlockError("Cannot use axis values with g80", col)
            _polar_not_with_g92(block, mode0)
            if not axes and mode0 in (520, 920):
                raise BlockError("All axes missing with g52 or g92", block.g_col(0))
        else:
            if covets:
                raise BlockError("Cannot use two g codes that both use axis values", col)
            if not has_axes and code not in (0, 10, 20, 30, 52):
                if code in UNSUPPORTED_G and code not in PROBES:  # G6.2 K.. needs none
                    raise unsupported(f"{UNSUPPORTED_G[code]} ({g_name(code)})", col)
                raise BlockError("All axes missing with motion code", col)
        block.motion = code
    elif covets:
        _polar_not_with_g92(block, mode0)
        if not axes and mode0 in (520, 920):
            raise BlockError("All axes missing with g52 or g92", block.g_col(0))
    elif has_axes:
        if motion_mode is None or motion_mode == 800:
            col = min(words[a][1] for a in AXES + OTHER_AXES + POLAR if a in words)
            raise BlockError("Cannot use axis values without a g code that uses them", col)
        block.motion = motion_mode
    elif any(k in words for k in "IJK") and motion_mode in (20, 30):
        block.motion = motion_mode
    if block.polar and block.motion is None:
        raise BlockError("Polar coordinates can only be used for motion",
                         min(words[w][1] for w in POLAR if w in words))
    feature = UNSUPPORTED_G.get(block.motion)
    if feature:
        raise unsupported(f"{feature} ({g_name(block.motion)})", block.g_col(1))


def _polar_not_with_g92(block: Block, mode0: int | None) -> None:
    if block.polar and mode0 == 920:
        raise BlockError("Polar coordinates can only be used for motion", block.g_col(0))


def check_g_codes(block: Block, distance_incremental: bool) -> None:
    """Group-0 rules (check_g_codes)."""
    mode0 = block.g.get(0)
    if mode0 is None:
        return
    code, col = mode0
    motion = block.motion
    if code == 40:
        if not block.has("P"):
            raise BlockError("Dwell time missing with g4", col)
        if block.value("P") < 0.0:
            raise BlockError("Negative p word used", block.col("P"))
        if motion in (20, 30):
            raise BlockError("G4 not allowed with G2 or G3 because they both use P", col)
    elif code == 100:
        l_value = block.value("L")
        p = block.value("P", -1.0)
        p_int = round(p)
        if l_value not in (1, 2, 10, 11, 20):
            raise BlockError("Line with G10 does not have L1, L10, L11, L2, or L20", col)
        if abs(p - p_int) > 0.0002:
            raise BlockError("P value not an integer with G10", block.col("P"))
        if l_value in (2, 20) and not 0 <= p_int <= 9:
            raise BlockError(f"P value out of range (0-9) with G10 L{int(l_value)}", block.col("P"))
    elif code == 53:
        if block.g.get(1, (None,))[0] not in (None, 52):
            raise BlockError("Between G5.2 and G5.3 codes, only additional G5.2 codes are "
                             "allowed.", col)
    elif code == 530:
        if motion not in (0, 10):
            raise BlockError("Must use g0 or g1 with g53", col)
        g3 = block.g.get(3, (None,))[0]
        if g3 == 910 or (g3 != 900 and distance_incremental):
            raise BlockError("Cannot use g53 incremental", col)


CHECKED_LETTERS = frozenset("DHIJKLPQR")


def check_other_codes(block: Block) -> None:
    """Which G code may use each non-axis word (check_other_codes)."""
    words = block.words
    if CHECKED_LETTERS.isdisjoint(words) and 14 not in block.g:
        return
    motion = block.motion
    mode0 = block.g.get(0, (None,))[0]
    g7 = block.g.get(7, (None,))[0]
    g13 = block.g.get(13, (None,))[0]
    spindle_mode = block.g.get(14, (None,))[0]
    if "D" in words and g7 not in (410, 411, 420, 421) and spindle_mode != 960:
        raise BlockError("D word with no G41, G41.1, G42, G42.1, or G96 to use it", block.col("D"))
    if "H" in words and block.g.get(8, (None,))[0] not in (430, 432) and motion != 760:
        raise BlockError("H word with no G43 or G76 to use it", block.col("H"))
    for letter, extra in (("I", (50, 51)), ("J", (50, 51)), ("K", (330, 331))):
        if letter in words and motion not in (20, 30, 760, 870, *extra) and \
                (letter == "K" or mode0 != 100):
            uses = {"I": "G2, G3, G5, G5.1, G10, G76, or G87",
                    "J": "G2, G3, G5, G5.1, G10, G76 or G87",
                    "K": "G2, G3, G33, G33.1, G76, or G87"}[letter]
            raise BlockError(f"{letter} word with no {uses} to use it", block.col(letter))
    m_stop = block.m.get(4, (None,))[0]
    user_m = 10 in block.m
    if "L" in words and not (810 <= (motion or 0) <= 890) and motion not in (760, 52, 730, 740) \
            and mode0 != 100 and g7 not in (410, 411, 420, 421) and m_stop != 98:
        raise BlockError("L word with no G10, cutter compensation, canned cycle, digital/analog "
                         "input, or NURBS code", block.col("L"))
    if "P" in words:
        if mode0 not in (100, 40) and g13 != 640 and m_stop != 98 and not user_m and \
                motion not in (760, 820, 840, 740, 860, 880, 890, 50, 52, 20, 30):
            raise BlockError("P word with no G2 G3 G4 G10 G64 G5 G5.2 G76 G82 G86 G88 G89"
                             " or M50 M51 M52 M53 M62 M63 M64 M65 M66 or user M code to use it",
                             block.col("P"))
        p = words["P"][0]
        if motion in (20, 30):
            if abs(round(p) - p) > 0.001:
                raise BlockError("P value not an integer with M19 G2 or G3", block.col("P"))
            if round(p) < 1:
                raise BlockError("P value should be 1 or greater with G2 or G3", block.col("P"))
    if "Q" in words and motion not in (830, 730, 50, 760) and mode0 != 100 and g13 != 640 \
            and not user_m and block.m.get(6, (None,))[0] != 61:
        raise BlockError("Q word with no G5, G10, G64, G73, G76, G83, M19, M66, M67, M68 or user M "
                         "code that uses it", block.col("Q"))
    if "R" in words and motion not in (20, 30, 760, 730) and not (810 <= (motion or 0) <= 890) \
            and mode0 != 100 and g13 != 640:
        raise BlockError("R word with no g code that uses it", block.col("R"))
    if spindle_mode == 960 and "S" not in words:
        raise BlockError("S word missing with G96", block.g_col(14))
