"""Blocks -> Program: LinuxCNC's modal state machine.

Each block runs in rs274ngc's order of execution: feed, spindle, tool, M codes, dwell,
plane, units, compensation, coordinate system, path control, distance modes, offsets and
homing, then motion, then stops. Parameter assignments take effect after the whole line is
read. Internally everything is mm and machine coordinates (program + offsets).
"""

from __future__ import annotations

import math

import numpy as np

from gcodetraj.errors import GcodeSemanticError, GcodetrajError, ProgramErrors, SourceSpot
from gcodetraj.gcode import modal
from gcodetraj.gcode.arcs import ijk_center, r_center
from gcodetraj.gcode.modal import Block, BlockError, unsupported
from gcodetraj.gcode.offsets import Offsets
from gcodetraj.gcode.params import Parameters
from gcodetraj.gcode.splines import NurbsBlock, bezier_control_points, nurbs_words
from gcodetraj.geometry.arc import PLANE_AXES, Arc
from gcodetraj.geometry.base import Dwell, Event, PathControl, PathMode, Program, Stop
from gcodetraj.geometry.line import Line
from gcodetraj.geometry.spline import Spline

MM_PER_INCH = 25.4
PLANES = {170: "G17", 180: "G18", 190: "G19"}
# centre words (first, second, not allowed) of each plane, with rs274ngc's messages
ARC_WORDS = {"G17": ("I", "J", "K", "xy"), "G18": ("K", "I", "J", "xz"),
             "G19": ("J", "K", "I", "yz")}
ARC_AXES_MISSING = {"G17": "X and y words missing for arc in xy plane",
                    "G18": "X and z words missing for arc in xz plane",
                    "G19": "Y and z words missing for arc in yz plane"}
WORK_SYSTEMS = {540: 0, 550: 1, 560: 2, 570: 3, 580: 4, 590: 5, 591: 6, 592: 7, 593: 8}
STOP_CODES = {0: "M0", 1: "M1", 2: "M2", 30: "M30", 60: "M60"}


class Interpreter:
    def __init__(self, filename: str, start=(0.0, 0.0, 0.0)):
        self.file = filename
        self.start = tuple(float(v) for v in start)
        self.pos = self.start
        self.items: list = []
        self.errors: list[GcodetrajError] = []
        self.params = Parameters(self)
        self.offsets = Offsets()
        self.scale = 1.0  # mm per program unit
        self.plane = "G17"
        self.incremental = False
        self.arc_absolute = False
        self.feed = 0.0  # mm/min
        self.control = PathControl()
        self.motion_mode: int | None = 800  # rs274ngc starts in G80
        self.tool: float | None = None
        self.g5_tangent = None  # end tangent (mm) of the previous move if it was a G5
        self.nurbs: NurbsBlock | None = None
        self.percent_program = False
        self.percent_seen = False
        self.done = False

    @property
    def inch(self) -> bool:
        return self.scale != 1.0

    # ---- driver -------------------------------------------------------------------------

    def run(self, blocks) -> None:
        self.percent_program = bool(blocks) and blocks[0].percent
        for raw in blocks:
            if self.done:
                break
            try:
                self.run_block(raw)
            except BlockError as e:
                spot = SourceSpot(self.file, raw.line, e.col or _first_col(raw), raw.text)
                self.errors.append(e.kind(e.message, spot))
            except GcodetrajError as e:
                if e.spot is None:
                    e.spot = SourceSpot(self.file, raw.line, _first_col(raw), raw.text)
                self.errors.append(e)
        if self.nurbs is not None and not self.done:
            self.errors.append(GcodeSemanticError(
                "G5.2 NURBS block not closed by G5.3", SourceSpot(self.file, self.nurbs.line)))

    def run_block(self, raw) -> None:
        if raw.percent:  # a program that opens with '%' ends at the next one
            self.done = self.percent_program and self.percent_seen
            self.percent_seen = True
            return
        if raw.block_delete:
            return
        if raw.o_word is not None:
            self.done = True  # control flow makes the rest of the file undefined here
            raise unsupported(f"O-word control flow ({raw.o_word})", _first_col(raw))
        block = self.read(raw)
        try:
            modal.reject_unsupported(block)
            modal.decide_motion(block, self.motion_mode)
            modal.check_g_codes(block, self.incremental)
            modal.check_other_codes(block)
        except BlockError:
            self.adopt_modes(block)
            raise
        self.execute(block)

    def adopt_modes(self, b: Block) -> None:
        """After a rejected block, take on its modal settings anyway, so that the lines
        after it are read as their author meant and report only their own errors."""
        g = b.g
        if "F" in b.words:
            self.feed = b.words["F"][0] * self.scale
        self.set_modes(g)
        motion = g[1][0] if 1 in g else self.motion_mode
        if 1 in g:
            self.motion_mode = motion
        if motion in (0, 10, 20, 30) and g.get(0, (None,))[0] not in modal.AXIS_COVETING:
            self.pos = self.target(b)

    def read(self, raw) -> Block:
        """Evaluate every word with the parameters as they were before this line, then
        apply the line's assignments."""
        first = _first_col(raw) if raw.assignments or not raw.words else raw.words[0].col
        block = Block(raw.line, first, {}, {}, {})
        words, g = block.words, block.g
        plain, plain_g = modal.PLAIN_LETTERS, modal.PLAIN_G_GROUPS
        for word in raw.words:
            letter, value, col = word.letter, word.value, word.col
            if type(value) is not float:
                value = self.evaluate(value, col)
            # the common words inline; everything else, and every error, in sort_words
            if letter in plain and letter not in words:
                words[letter] = (value, col)
                continue
            if letter == "G":
                group = plain_g.get(modal.G_BY_VALUE.get(value))
                if group is not None and group not in g:
                    g[group] = (modal.G_BY_VALUE[value], col)
                    continue
            if letter != "N":
                modal.sort_words(block, letter, value, col)
        if raw.assignments:
            values = [(a.target, a.value if type(a.value) is float
                       else self.evaluate(a.value, a.col)) for a in raw.assignments]
            for target, value in values:
                self.params[target] = value
        return block

    def evaluate(self, expr, col: int) -> float:
        try:
            value = float(expr.evaluate(self.params))
        except (ArithmeticError, ValueError) as e:
            raise BlockError(f"cannot evaluate expression: {e}", col) from e
        if not math.isfinite(value):
            raise BlockError("expression value is not finite", col)
        return value

    # ---- one block, in rs274ngc's order -------------------------------------------------

    def execute(self, b: Block) -> None:
        g, m, w = b.g, b.m, b.words
        if "F" in w:
            self.feed = w["F"][0] * self.scale
        mode0 = None
        if m or len(g) > (1 in g) or "S" in w or "T" in w:  # most CAM lines are just motion
            mode0 = self.before_motion(b)
        if b.motion is not None:
            self.motion(b, mode0 == 530)
        if mode0 == 53:
            self.finish_nurbs(b)
        if 4 in m:
            code = m[4][0]
            self.items.append(Stop(b.line, STOP_CODES[code]))
            self.done = code in (2, 30)

    def before_motion(self, b: Block) -> int | None:
        """Events, dwell, modal settings and group-0 codes; returns the group-0 code."""
        g, m, w, line = b.g, b.m, b.words, b.line
        items = self.items
        if 14 in g:
            items.append(Event(line, modal.g_name(g[14][0]), b.value("S")))
        if "S" in w:
            items.append(Event(line, "S", w["S"][0]))
        if "T" in w:
            self.tool = w["T"][0]
            items.append(Event(line, "T", self.tool))
        for group in (6, 7, 8, 9):
            if group in m:
                items.append(Event(line, f"M{m[group][0]}", self.tool if group == 6 else None))
        mode0 = g.get(0, (None,))[0]
        if mode0 == 40:
            items.append(Dwell(line, w["P"][0]))
        self.set_modes(g)
        if 13 in g:
            self.set_path_control(b)
        if mode0 is not None and mode0 not in (40, 53, 530):
            self.modal_zero(b, mode0)
        return mode0

    def set_modes(self, g: dict) -> None:
        """Plane, units, coordinate system and distance modes (path control comes between
        the system and the distance modes in rs274ngc, and depends on neither)."""
        if 2 in g:
            self.plane = PLANES.get(g[2][0], self.plane)
        if 6 in g:
            self.scale = MM_PER_INCH if g[6][0] == 200 else 1.0
        if 12 in g:
            self.offsets.select(WORK_SYSTEMS[g[12][0]])
        if 3 in g:
            self.incremental = g[3][0] == 910
        if 4 in g:
            self.arc_absolute = g[4][0] == 901

    def set_path_control(self, b: Block) -> None:
        code = b.g[13][0]
        if code == 610:
            self.control = PathControl(PathMode.EXACT_PATH)
        elif code == 611:
            self.control = PathControl(PathMode.EXACT_STOP)
        else:
            p = b.value("P")
            q = b.value("Q", p)  # LinuxCNC: Q defaults to P
            for letter, v in (("P", p), ("Q", q)):
                if v is not None and v < 0.0:
                    raise BlockError(f"Negative {letter.lower()} word used", b.col(letter))
            self.control = PathControl(PathMode.BLEND,
                                       None if p is None else p * self.scale,
                                       None if q is None else q * self.scale)

    def axis_values(self, b: Block) -> dict:
        s = self.scale
        return {i: b.words[a][0] * s for i, a in enumerate("XYZ") if a in b.words}

    def modal_zero(self, b: Block, code: int) -> None:
        """G10, G28/G30 (and .1), G52, G92 and its variants."""
        off = self.offsets
        if code == 100:
            l_word = int(b.value("L"))
            if l_word not in (2, 20):
                raise unsupported(f"tool table changes (G10 L{l_word})", b.g_col(0))
            if b.value("R", 0.0) != 0.0:
                raise unsupported("coordinate system rotation (G10 L2 R)", b.col("R"))
            p = round(b.value("P"))
            if l_word == 2:
                off.set_work(p, self.axis_values(b))
            else:
                off.set_work_here(p, self.axis_values(b), self.pos)
        elif code in (280, 300):
            self.go_home(b, code)
        elif code in (281, 301):
            off.home[code - 1] = list(self.pos)
        elif code == 520:
            off.set_axis(self.axis_values(b))
        elif code == 920:
            off.set_axis_here(self.axis_values(b), self.pos)
        elif code in (921, 922):
            off.clear_axis(keep_saved=code == 922)
        elif code == 923:
            off.restore_axis()

    def go_home(self, b: Block, code: int) -> None:
        """G28/G30: rapid through the programmed point (if any axes are given) to the stored
        home, which is machine 0,0,0 unless G28.1/G30.1 stored another."""
        home = self.offsets.home[code]
        given = [i for i, a in enumerate("XYZ") if a in b.words]
        if given:
            self.rapid(b.line, self.target(b))
            final = list(self.pos)
            for i in given:
                final[i] = home[i]
            self.rapid(b.line, tuple(final))
        else:
            self.rapid(b.line, tuple(home))

    # ---- motion -------------------------------------------------------------------------

    def target(self, b: Block, machine: bool = False) -> tuple[float, float, float]:
        """End point of a move in machine mm: G90/G91 in the current system, or G53."""
        w, s = b.words, self.scale
        x, y, z = self.pos
        if machine:
            o = (0.0, 0.0, 0.0)
        elif self.incremental:
            o = self.pos
        else:
            o = self.offsets.origin
        if "X" in w:
            x = w["X"][0] * s + o[0]
        if "Y" in w:
            y = w["Y"][0] * s + o[1]
        if "Z" in w:
            z = w["Z"][0] * s + o[2]
        return x, y, z

    def rapid(self, line: int, end) -> None:
        start, self.pos = self.pos, end
        if end != start:
            self.items.append(Line(start, end, line, math.inf, self.control, "rapid"))

    def motion(self, b: Block, machine: bool) -> None:
        """The block's motion. The position moves to the programmed end before any check,
        so that a rejected move does not shift the moves after it."""
        code = b.motion
        if self.nurbs is not None and code != 52:
            self.nurbs = None
            raise BlockError("G5.2 NURBS block not closed by G5.3 before other motion", b.g_col(1))
        if code != 50:
            self.g5_tangent = None
        self.motion_mode = code
        if code == 52:
            self.nurbs_point(b, b.g_col(1))
        elif code == 0:
            self.rapid(b.line, self.target(b, machine))
        elif code != 800:
            start, end = self.pos, self.target(b, machine)
            self.pos = end
            if code == 10:
                if self.feed == 0.0:
                    raise BlockError("Cannot do g1 with zero feed rate", b.g_col(1))
                if end != start:
                    self.items.append(Line(start, end, b.line, self.feed / 60.0, self.control))
            elif code in (20, 30):
                self.arc(b, start, end, code == 20, b.g_col(1))
            else:
                self.bezier(b, start, end, code == 51, b.g_col(1))

    def arc(self, b: Block, start, end, clockwise: bool, col: int) -> None:
        w = b.words
        has_r = "R" in w
        has_ijk = "I" in w or "J" in w or "K" in w
        if not has_r and not has_ijk:
            raise BlockError("R i j k words all missing for arc", col)
        if has_r and has_ijk:
            raise BlockError("Mixed radius ijk format for arc", col)
        if self.feed == 0.0:
            raise BlockError("Cannot make arc with zero feed rate", col)
        plane = self.plane
        first, second, foreign, name = ARC_WORDS[plane]
        ia, ib, _ = PLANE_AXES[plane]
        if has_ijk:
            if foreign in w:
                raise BlockError(f"{foreign} word given for arc in {name} plane", b.col(foreign))
            for letter in (first, second):
                if letter not in w and self.arc_absolute:
                    raise BlockError(f"{letter} word missing in absolute center arc", col)
        elif not ("XYZ"[ia] in w or "XYZ"[ib] in w):
            raise BlockError(ARC_AXES_MISSING[plane], col)
        s, o = self.scale, self.offsets.origin
        p_start = ((start[ia] - o[ia]) / s, (start[ib] - o[ib]) / s)
        p_end = ((end[ia] - o[ia]) / s, (end[ib] - o[ib]) / s)
        if has_r:
            c = r_center(p_start, p_end, w["R"][0], clockwise, self.inch, col)
        else:
            offset = (b.value(first, 0.0), b.value(second, 0.0))
            c = ijk_center(plane, p_start, p_end, offset, self.arc_absolute, self.inch, col)
        center = list(start)
        center[ia], center[ib] = c[0] * s + o[ia], c[1] * s + o[ib]
        turns = round(b.value("P", 1.0))
        rotation = -turns if clockwise else turns
        self.items.append(Arc.from_rotation(start, end, center, plane, rotation, b.line,
                                            self.feed / 60.0, self.control))

    def bezier(self, b: Block, start, end, quadratic: bool, col: int) -> None:
        if self.feed == 0.0:
            raise BlockError("Cannot make arc with zero feed rate", col)
        if self.plane != "G17":
            raise BlockError("Splines must be in the XY plane", col)
        if "Z" in b.words:
            raise BlockError("Splines may not have motion in Z, A, B, or C", b.col("Z"))
        ctrl, self.g5_tangent = bezier_control_points(b, start, end, self.scale, quadratic,
                                                      self.g5_tangent, col)
        if any(p != start for p in ctrl):  # all points at the start: no motion
            self.items.append(Spline(ctrl, len(ctrl) - 1, b.line, self.feed / 60.0, self.control))

    def nurbs_point(self, b: Block, col: int) -> None:
        has_point, weight = nurbs_words(b, self.plane, self.nurbs is not None, col)
        if self.feed == 0.0:
            raise BlockError("Cannot make a NURBS with 0 feedrate", col)
        if self.nurbs is None:
            first_weight = weight if not has_point and weight > 0 else 1.0
            self.nurbs = NurbsBlock(self.pos, first_weight, b.line, self.plane)
        order = b.value("L")
        if order is not None and order > 3:
            self.nurbs.order = int(order)
        if has_point:
            self.nurbs.add(self.target(b), weight)

    def finish_nurbs(self, b: Block) -> None:
        if self.motion_mode != 52:
            raise BlockError("Cannot use G5.3 without G5.2 first", b.g_col(0))
        if self.nurbs is None:  # its G5.2 line was rejected, and reported
            self.motion_mode = None
            return
        nurbs, self.nurbs = self.nurbs, None
        self.motion_mode = None
        self.pos = nurbs.points[-1]
        spline = nurbs.finish(self.feed / 60.0, self.control, b.g_col(0))
        if any(p != nurbs.points[0] for p in nurbs.points):
            self.items.append(spline)


def _first_col(raw) -> int:
    cols = [items[0].col for items in (raw.words, raw.assignments) if items]
    return min(cols) if cols else 1


def interpret(parsed, filename: str, start=(0.0, 0.0, 0.0)) -> Program:
    """Run the parsed blocks; raise ProgramErrors with the syntax errors and every semantic
    error found (interpretation continues after a bad block)."""
    interp = Interpreter(filename, start)
    interp.run(parsed.blocks)
    errors = list(parsed.errors) + interp.errors
    if errors:
        errors.sort(key=lambda e: (e.spot.line, e.spot.col) if e.spot else (0, 0))
        raise ProgramErrors(errors)
    return Program(filename, np.array(interp.start), interp.items)
