"""Canned cycles G73, G74, G81-G87, G89 (G88's manual retract is refused), expanded into rapids, feeds, dwells and spindle
events as rs274ngc's convert_cycle_xy/_zx/_yz and convert_cycle_g8x do (interp_cycles.cc).

A cycle works in three coordinates of the program (its units, the active system): ``aa`` and
``bb`` in the plane, ``cc`` along the drilling axis (G17: X Y Z, G18: Z X Y, G19: Y Z X).
Its moves run in exact-path mode, as LinuxCNC switches to CANON_EXACT_PATH for them.
"""

from __future__ import annotations

from dataclasses import dataclass

from gcodetraj.gcode import codes as C
from gcodetraj.gcode.modal import Block, BlockError
from gcodetraj.gcode.polar import AT_ORIGIN_G91, cycle_xy, polar_col, polar_step
from gcodetraj.geometry.base import Dwell, Event, PathControl, PathMode

# program axis index of aa, bb, cc per plane, and their letters
CYCLE_AXES = {"G17": (0, 1, 2), "G18": (2, 0, 1), "G19": (1, 2, 0)}
AXIS_LETTERS = "XYZ"
R_BELOW = {"G17": "R less than z in cycle in xy plane", "G18": "R less than y in cycle in xz plane",
           "G19": "R less than x in cycle in yz plane"}
NO_DEPTH = {"G17": "Z value unspecified in xy plane canned cycle",
            "G18": "Y value unspecified in xz plane canned cycle",
            "G19": "X value unspecified in yz plane canned cycle"}
DWELL_MISSING = {C.G_82: "Dwell time p word missing with g82", C.G_86: "Dwell time p word missing with g86",
                 C.G_89: "Dwell time p word missing with g89"}
Q_MISSING = {C.G_73: "Q word missing with g73", C.G_83: "Q word missing with g83"}
# rs274 (LinuxCNC 2.9) backs off 0.010 inch above the last peck depth before feeding on
PECK_CLEARANCE_MM = 0.254
EXACT = PathControl(PathMode.EXACT_PATH)


@dataclass
class CycleMemory:
    """What a cycle remembers for the next block of the same cycle (settings->cycle_*)."""

    r: float = 0.0
    depth: float = 0.0  # the depth word as given (absolute, or incremental from R)
    p: float = 0.0
    q: float = 0.0
    ijk: tuple = (0.0, 0.0, 0.0)
    initial_level: float | None = None  # cycle_il: the drilling-axis level before the first cycle


def run_cycle(interp, b: Block, code: int, previous_mode: int | None) -> None:
    """One canned-cycle block (all its L repeats)."""
    col = b.g_col(C.GROUP_MOTION)
    if interp.feed == 0.0:
        raise BlockError("Cannot feed with zero feed rate", col)
    if interp.comp.side is not None:
        raise BlockError("Cannot use canned cycles with cutter compensation on", col)
    mem, same = interp.cycle, previous_mode == code
    w = b.words
    if "R" not in w and not same:
        raise BlockError("R clearance plane unspecified in cycle", col)
    r_word = w["R"][0] if "R" in w else mem.r
    repeats = int(b.value("L", 1))
    if repeats == 0:
        raise BlockError("Cannot do zero repeats of cycle", b.col("L"))
    plane = interp.plane
    if b.polar and plane != "G17":  # a G18/G19 on the cycle's own line: LinuxCNC ignores them
        raise BlockError("Cannot use polar coordinate except in G17 plane", polar_col(b))
    ia, ib, ic = CYCLE_AXES[plane]
    la, lb, lc = (AXIS_LETTERS[i] for i in (ia, ib, ic))
    if lc not in w and not same:
        raise BlockError(NO_DEPTH[plane], col)
    depth_word = w[lc][0] if lc in w else mem.depth
    current = interp.program_position()
    if mem.initial_level is None:
        mem.initial_level = current[ic]
    old_cc = mem.initial_level
    stretch, turn = b.value("@", 0.0), b.value("^", 0.0)  # polar words: G17 only
    if interp.incremental:
        da, db = b.value(la, 0.0), b.value(lb, 0.0)
        r = r_word + old_cc
        cc = r + depth_word
        aa, bb = current[ia], current[ib]
    else:
        da = db = stretch = turn = 0.0
        r, cc = r_word, depth_word
        if b.polar:
            aa, bb = cycle_xy(b, current[ia], current[ib])
        else:
            aa, bb = b.value(la, current[ia]), b.value(lb, current[ib])
    if r < cc:
        raise BlockError(R_BELOW[plane], b.col("R"))
    p, q, ijk = _cycle_words(b, code, same, mem)
    current_cc = current[ic]

    def point(a, bv, c):
        pt = [0.0, 0.0, 0.0]
        pt[ia], pt[ib], pt[ic] = a, bv, c
        return pt

    if old_cc < r:
        interp.program_move(b.line, point(current[ia], current[ib], r), None)
        old_cc = current_cc = r
    clear = r if interp.retract_to_r else old_cc

    def traverse(a, bv, c):
        interp.program_move(b.line, point(a, bv, c), None, EXACT)

    def feed(a, bv, c):
        interp.program_move(b.line, point(a, bv, c), interp.feed, EXACT)

    for repeat in range(repeats):
        aa, bb = aa + da, bb + db
        if stretch:  # each repeat moves the hole out and around the origin
            aa, bb = polar_step(aa, bb, stretch, 0.0, AT_ORIGIN_G91, col)
        if turn:
            aa, bb = polar_step(aa, bb, 0.0, turn, AT_ORIGIN_G91, col)
        if repeat == 0 and current_cc > r:
            traverse(aa, bb, current_cc)
            traverse(aa, bb, r)
        else:
            traverse(aa, bb, clear)
            if clear > r:
                traverse(aa, bb, r)
        _cycle_body(interp, b, code, aa, bb, r, clear, cc, p, q, ijk, traverse, feed, col)
    mem.r, mem.depth, mem.p, mem.q, mem.ijk = r_word, depth_word, p, q, ijk


def _cycle_words(b: Block, code: int, same: bool, mem: CycleMemory):
    """P, Q and I J K of the cycle, from the block or remembered from the last one."""
    p, q, ijk = mem.p, mem.q, mem.ijk
    if code in DWELL_MISSING and not same and "P" not in b.words:
        raise BlockError(DWELL_MISSING[code], b.g_col(C.GROUP_MOTION))
    if "P" in b.words:
        p = b.words["P"][0]
    if code in Q_MISSING:
        if not same and "Q" not in b.words:
            raise BlockError(Q_MISSING[code], b.g_col(C.GROUP_MOTION))
        q = b.value("Q", q)
        if q <= 0.0:
            raise BlockError("Negative or zero q value used", b.col("Q"))
    if code == C.G_87:
        if not same:
            for letter in "IJK":
                if letter not in b.words:
                    raise BlockError(f"{letter} word missing with g87", b.g_col(C.GROUP_MOTION))
        ijk = tuple(b.value(letter, old) for letter, old in zip("IJK", ijk))
    return p, q, ijk


def _cycle_body(interp, b, code, aa, bb, r, clear, cc, p, q, ijk, traverse, feed, col):
    """One repeat at (aa, bb): the tool stands at the R level when this starts."""
    line = b.line
    items = interp.items
    if code == C.G_81:
        feed(aa, bb, cc)
        traverse(aa, bb, clear)
    elif code == C.G_82:
        feed(aa, bb, cc)
        _dwell(items, line, p)
        traverse(aa, bb, clear)
    elif code in (C.G_73, C.G_83):
        back_off = PECK_CLEARANCE_MM / interp.scale
        depth = r - q
        while depth > cc:
            feed(aa, bb, depth)
            traverse(aa, bb, r if code == C.G_83 else depth + back_off)
            if code == C.G_83:
                traverse(aa, bb, depth + back_off)
            depth -= q
        feed(aa, bb, cc)
        traverse(aa, bb, clear)
    elif code in (C.G_74, C.G_84):
        forward, reverse = ("M3", "M4") if code == C.G_84 else ("M4", "M3")
        if interp.spindle is None:
            raise BlockError(f"Spindle not turning in {C.g_name(code)}", col)
        if interp.spindle != forward:
            way = "counterclockwise" if code == C.G_84 else "clockwise"
            raise BlockError(f"Spindle turning {way} in {C.g_name(code)}", col)
        feed(aa, bb, cc)
        items += [Event(line, "M5"), Event(line, reverse)]
        _dwell(items, line, p)
        feed(aa, bb, clear)
        items += [Event(line, "M5"), Event(line, forward)]
    elif code == C.G_85:
        feed(aa, bb, cc)
        feed(aa, bb, r)
        traverse(aa, bb, clear)
    elif code == C.G_86:
        turning = _turning(interp, code, col)
        feed(aa, bb, cc)
        _dwell(items, line, p)
        items.append(Event(line, "M5"))
        traverse(aa, bb, clear)
        items.append(Event(line, turning))
    elif code == C.G_87:
        turning = _turning(interp, code, col)
        i, j, k = ijk
        middle = cc + k if interp.incremental else k
        oa, ob = aa + i, bb + j
        traverse(oa, ob, r)
        items += [Event(line, "M5"), Event(line, "M19")]
        traverse(oa, ob, cc)
        traverse(aa, bb, cc)
        items.append(Event(line, turning))
        feed(aa, bb, middle)
        feed(aa, bb, cc)
        items += [Event(line, "M5"), Event(line, "M19")]
        traverse(oa, ob, cc)
        traverse(oa, ob, clear)
        traverse(aa, bb, clear)
        items.append(Event(line, turning))
    elif code == C.G_89:
        feed(aa, bb, cc)
        _dwell(items, line, p)
        feed(aa, bb, clear)


def _turning(interp, code: int, col: int) -> str:
    if interp.spindle is None:
        raise BlockError(f"Spindle not turning in g{code // 10}", col)
    return interp.spindle


def _dwell(items, line: int, seconds: float) -> None:
    if seconds > 0.0:
        items.append(Dwell(line, seconds))
