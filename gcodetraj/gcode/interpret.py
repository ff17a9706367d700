"""Blocks -> Program: LinuxCNC's modal state machine.

Each block runs in rs274ngc's order of execution: comments (messages), feed, spindle, tool,
M codes, dwell, plane, units, compensation, tool length, coordinate system, path control,
distance and retract modes, offsets and homing, then motion, then stops and subprogram
calls. Parameter assignments take effect after the whole line is read. O-word lines and
M98/M99 steer which block runs next (gcode/flow.py). Internally everything is mm and
machine coordinates (gcode/offsets.py: rotated program + offsets + tool offset).
"""

from __future__ import annotations

import math
import os

import numpy as np

from gcodetraj.errors import GcodeSemanticError, GcodetrajError, ProgramErrors, SourceSpot
from gcodetraj.gcode import codes as C
from gcodetraj.gcode import modal
from gcodetraj.gcode.arcs import ijk_center, r_center
from gcodetraj.gcode.comments import run_comments
from gcodetraj.gcode.comp import LEFT, RIGHT, CutterComp
from gcodetraj.gcode.cycles import CycleMemory, run_cycle
from gcodetraj.gcode.flow import BudgetExceeded, Flow, index_unit
from gcodetraj.gcode.modal import Block, BlockError, unsupported
from gcodetraj.gcode.offsets import Offsets
from gcodetraj.gcode.options import GcodeOptions
from gcodetraj.gcode.params import Parameters
from gcodetraj.gcode.polar import check_polar, polar_col, polar_xy
from gcodetraj.gcode.splines import NurbsBlock, bezier_control_points, nurbs_words
from gcodetraj.gcode.tools import ToolTable
from gcodetraj.geometry.arc import PLANE_AXES, Arc
from gcodetraj.geometry.base import Dwell, Event, PathControl, PathMode, Program, Stop
from gcodetraj.geometry.line import Line
from gcodetraj.geometry.spline import Spline

MM_PER_INCH = 25.4
PLANES = {C.G_17: "G17", C.G_18: "G18", C.G_19: "G19"}
# centre words (first, second, not allowed) of each plane, with rs274ngc's messages
ARC_WORDS = {"G17": ("I", "J", "K", "xy"), "G18": ("K", "I", "J", "xz"),
             "G19": ("J", "K", "I", "yz")}
ARC_AXES_MISSING = {"G17": "X and y words missing for arc in xy plane",
                    "G18": "X and z words missing for arc in xz plane",
                    "G19": "Y and z words missing for arc in yz plane"}
WORK_SYSTEMS = {C.G_54: 0, C.G_55: 1, C.G_56: 2, C.G_57: 3, C.G_58: 4, C.G_59: 5,
                C.G_59_1: 6, C.G_59_2: 7, C.G_59_3: 8}
STOP_CODES = {C.M_0: "M0", C.M_1: "M1", C.M_2: "M2", C.M_30: "M30", C.M_60: "M60"}
SPINDLE_CODES = {C.M_3: "M3", C.M_4: "M4", C.M_5: None}
CALL_CODES = (C.M_98, C.M_99)


class Interpreter:
    def __init__(self, filename: str, start=(0.0, 0.0, 0.0), options: GcodeOptions | None = None):
        options = options or GcodeOptions()
        self.file = filename
        self.options = options
        self.start = tuple(float(v) for v in start)
        self.pos = self.start
        self.items: list = []
        self.errors: list[GcodetrajError] = []
        self.notes: list[str] = []  # what was read and ignored, or assumed
        self.messages: list[tuple[str, int, str]] = []  # (MSG,..) (DEBUG,..) (PRINT,..)
        self.params = Parameters(self)
        self.offsets = Offsets()
        self.tools: ToolTable = options.tools()
        self.scale = 1.0  # mm per program unit
        self.plane = "G17"
        self.incremental = False
        self.arc_absolute = False
        self.retract_to_r = True  # G99 (True) or G98; G99 at start, as rs274ngc
        self.inverse_time = False  # G93: F is 1 / (minutes the move takes)
        self.feed = 0.0  # mm/min
        self.speed = 0.0  # S, rpm
        self.spindle: str | None = None  # "M3", "M4" or None (stopped)
        self.control = PathControl()
        self.motion_mode: int | None = C.G_80  # rs274ngc starts in G80
        self.cycle = CycleMemory()
        self.comp = CutterComp(self)  # cutter radius compensation
        self.exit_start = None  # after G40: where the exit move starts (the tool's point)
        self.tool: float | None = None  # the tool in the spindle
        self.selected_tool: float | None = None  # the tool T selected for the next M6
        self.tool_offset = [0.0, 0.0, 0.0]  # mm, as applied by G43
        self.tool_diameter = 0.0
        self.g5_tangent = None  # end tangent (mm) of the previous move if it was a G5
        self.nurbs: NurbsBlock | None = None
        self.percent_program = False
        self.percent_seen = False
        self.done = False
        self.line = 0
        self.flow: Flow | None = None

    @property
    def inch(self) -> bool:
        return self.scale != 1.0

    def note(self, line: int, text: str, file: str | None = None) -> None:
        """Tell the user once per kind of thing (the first line it happened on)."""
        if not any(n.endswith(f": note: {text}") for n in self.notes):
            self.notes.append(f"{file or self.file}:{line}: note: {text}")

    # ---- driver -------------------------------------------------------------------------

    def run(self, blocks) -> None:
        self.percent_program = bool(blocks) and blocks[0].percent
        main = index_unit(self.file, blocks)
        self.errors += main.errors
        if main.errors:
            return
        self.flow = flow = Flow(self, main, self.options.subroutine_path,
                                os.path.dirname(os.path.abspath(self.file)), self.options.loop_budget)
        frames = flow.frames
        while not self.done:
            frame = frames[-1]
            if frame.pc < len(frame.unit.blocks) and flow.steps < flow.budget:
                raw = frame.unit.blocks[frame.pc]  # the common case, inline
                frame.pc += 1
                flow.steps += 1
            else:
                try:
                    step = flow.next_block()
                except GcodetrajError as e:
                    self.errors.append(e)
                    break
                if step is None:
                    break
                raw, frame = step
            try:
                self.run_block(raw, frame)
            except BlockError as e:
                col = _first_col(raw) if raw.o_word is not None or not e.col else e.col
                self.fail(frame, raw, e.kind(e.message, self.spot(frame, raw, col)))
            except BudgetExceeded as e:
                self.errors.append(e)
                break
            except GcodetrajError as e:
                if e.spot is None:
                    e.spot = self.spot(frame, raw, _first_col(raw))
                self.fail(frame, raw, e)
        if self.comp.queue and not self.errors:
            self.comp.flush_at(*self.comp.current[:2])
        if self.nurbs is not None and not self.done and not self.errors:
            self.errors.append(GcodeSemanticError(
                "G5.2 NURBS block not closed by G5.3", SourceSpot(self.file, self.nurbs.line)))

    def spot(self, frame, raw, col: int) -> SourceSpot:
        return SourceSpot(frame.unit.file, raw.line, col, raw.text)

    def fail(self, frame, raw, error: GcodetrajError) -> None:
        """Record an error. Straight-line code goes on to report the next one; inside a
        subroutine, a loop or after a control line, what runs next is not known: stop."""
        if frame.call_spot is not None:
            call = frame.call_spot
            where = f"line {call.line}" if call.file == frame.unit.file else f"{call.file}:{call.line}"
            error.message += f" (in subroutine O{frame.label}, called from {where})"
        self.errors.append(error)
        if len(self.flow.frames) > 1 or raw.o_word is not None or self.flow.loop_spot is not None:
            self.done = True

    def run_block(self, raw, frame) -> None:
        self.line = raw.line
        if raw.percent:  # a program that opens with '%' ends at the next one
            if frame.kind == "main":
                self.done = self.percent_program and self.percent_seen
                self.percent_seen = True
            return
        if raw.block_delete and self.options.block_delete:
            return
        if raw.comments:
            run_comments(self, raw, frame.unit.file)
        if raw.o_word is not None:
            self.flow.o_line(raw, frame)
            return
        block = self.read(raw)
        try:
            if block.polar:
                check_polar(block, self.plane)
            modal.decide_motion(block, self.motion_mode)
            modal.reject_unsupported(block, self.motion_mode)
            modal.check_g_codes(block, self.incremental)
            modal.check_other_codes(block)
        except BlockError:
            self.adopt_modes(block)
            raise
        self.execute(block, raw, frame)

    def adopt_modes(self, b: Block) -> None:
        """After a rejected block, take on its modal settings anyway, so that the lines
        after it are read as their author meant and report only their own errors."""
        g = b.g
        if "F" in b.words:
            self.feed = b.words["F"][0] * self.scale
        self.set_modes(g)
        motion = g[C.GROUP_MOTION][0] if C.GROUP_MOTION in g else self.motion_mode
        if C.GROUP_MOTION in g:
            self.motion_mode = motion
        if motion in (C.G_0, C.G_1, C.G_2, C.G_3) and not b.polar and \
                g.get(C.GROUP_NON_MODAL, (None,))[0] not in modal.AXIS_COVETING:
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

    def evaluate_o(self, expr) -> float:
        """An O-word's [argument]: a number or an expression."""
        return expr if type(expr) is float else self.evaluate(expr, 1)

    def evaluate(self, expr, col: int) -> float:
        try:
            value = float(expr.evaluate(self.params))
        except (ArithmeticError, ValueError) as e:
            raise BlockError(f"cannot evaluate expression: {e}", col) from e
        if not math.isfinite(value):
            raise BlockError("expression value is not finite", col)
        return value

    # ---- one block, in rs274ngc's order -------------------------------------------------

    def execute(self, b: Block, raw=None, frame=None) -> None:
        g, m, w = b.g, b.m, b.words
        if "F" in w:
            self.feed = w["F"][0] * self.scale
        mode0 = None
        if m or len(g) > (C.GROUP_MOTION in g) or "S" in w or "T" in w:  # most lines: motion
            mode0 = self.before_motion(b)
        if b.motion is not None:
            self.motion(b, mode0 == C.G_53)
        if mode0 == C.G_5_3:
            self.finish_nurbs(b)
        stop = m.get(C.M_GROUP_STOP) if m else None
        if stop is not None:
            code = stop[0]
            if code == C.M_98:
                self.flow.m98(b, frame, raw)
            elif code == C.M_99:
                self.flow.m99(b, frame)
            else:
                if self.comp.queue:  # convert_stop: the queued moves end where the tool is
                    self.comp.flush_at(*self.comp.current[:2])
                self.items.append(Stop(b.line, STOP_CODES[code]))
                self.done = code in (C.M_2, C.M_30)
                if self.done or code == C.M_60:
                    self.comp.reset()

    def before_motion(self, b: Block) -> int | None:
        """Events, dwell, modal settings and group-0 codes; returns the group-0 code."""
        g, m, w, line = b.g, b.m, b.words, b.line
        items = self.items
        if C.GROUP_SPINDLE_MODE in g:
            items.append(Event(line, modal.g_name(g[C.GROUP_SPINDLE_MODE][0]), b.value("S")))
        if "S" in w:
            self.speed = w["S"][0]
            items.append(Event(line, "S", w["S"][0]))
        if "T" in w:
            self.selected_tool = w["T"][0]
            items.append(Event(line, "T", self.selected_tool))
        if C.M_GROUP_TOOL in m:
            self.change_tool(b)
        for group in (C.M_GROUP_SPINDLE, C.M_GROUP_COOLANT, C.M_GROUP_OVERRIDE):
            if group in m:
                code = m[group][0]
                if group == C.M_GROUP_SPINDLE:
                    self.spindle = SPINDLE_CODES.get(code, self.spindle)
                items.append(Event(line, f"M{code}"))
        if C.M_GROUP_USER in m:
            self.note(line, f"user M code M{m[C.M_GROUP_USER][0]} ignored (on LinuxCNC it "
                            "runs a program; gcodetraj never runs anything)")
        mode0 = g.get(C.GROUP_NON_MODAL, (None,))[0]
        if mode0 == C.G_4:
            items.append(Dwell(line, w["P"][0]))
        self.set_modes(g)
        if C.GROUP_CUTTER_COMP in g:
            self.cutter_comp(b)
        if C.GROUP_TOOL_LENGTH in g:
            self.tool_length(b)
        if C.GROUP_PATH_CONTROL in g:
            self.set_path_control(b)
        if mode0 is not None and mode0 not in (C.G_4, C.G_5_3, C.G_53):
            self.modal_zero(b, mode0)
        return mode0

    def set_modes(self, g: dict) -> None:
        """Plane, units, coordinate system, distance and retract modes (path control comes
        between the system and the distance modes in rs274ngc, and depends on neither)."""
        if C.GROUP_PLANE in g:
            self.plane = PLANES.get(g[C.GROUP_PLANE][0], self.plane)
        if C.GROUP_UNITS in g:
            self.scale = MM_PER_INCH if g[C.GROUP_UNITS][0] == C.G_20 else 1.0
        if C.GROUP_COORD_SYSTEM in g:
            self.offsets.select(WORK_SYSTEMS[g[C.GROUP_COORD_SYSTEM][0]])
        if C.GROUP_DISTANCE in g:
            self.incremental = g[C.GROUP_DISTANCE][0] == C.G_91
        if C.GROUP_ARC_DISTANCE in g:
            self.arc_absolute = g[C.GROUP_ARC_DISTANCE][0] == C.G_90_1
        if C.GROUP_RETRACT in g:
            self.retract_to_r = g[C.GROUP_RETRACT][0] == C.G_99
        if C.GROUP_FEED_MODE in g:
            self.inverse_time = g[C.GROUP_FEED_MODE][0] == C.G_93

    # ---- tools --------------------------------------------------------------------------

    def cutter_comp(self, b: Block) -> None:
        """G40, G41/G42 [D tool number], G41.1/G42.1 D diameter (convert_cutter_compensation)."""
        code, col = b.g[C.GROUP_CUTTER_COMP]
        if code == C.G_40:
            if self.comp.off():
                self.exit_start = self.comp.out
            return
        side = LEFT if code in (C.G_41, C.G_41_1) else RIGHT
        name = C.g_name(code)
        if code in (C.G_41_1, C.G_42_1):
            if "D" not in b.words:
                raise BlockError(f"{name[:3]}.1 with no D word", col)
            orientation = int(b.value("L", 0))
            if orientation and self.plane != "G18":
                raise BlockError(f"{name[:3]}.1 with L word, but plane is not G18", b.col("L"))
            radius = b.words["D"][0] / 2.0
        else:
            number = b.value("D", self.tool if self.tool is not None else 0.0)
            if number != round(number):
                raise BlockError(f"{name} requires D word to be a whole number", b.col("D"))
            if number < 0:
                raise BlockError("Negative D word tool radius index used", b.col("D"))
            tool = self.tools.get(int(number))
            if tool is None and self.tools.source is None:
                self.note(b.line, f"{name} D{int(number)}: no tool table given (--tool-table), "
                                  "compensation radius taken as 0")
            elif tool is None and number != 0:
                raise BlockError(f"Tool {int(number)} is not in the tool table "
                                 f"{self.tools.source}", b.col("D"))
            orientation = tool.orientation if tool else 0
            if orientation not in (0, 9) and self.plane != "G18":
                raise BlockError(f"{name} with lathe tool, but plane is not G18", col)
            radius = (tool.diameter if tool else 0.0) / self.scale / 2.0
        self.comp.on(side, radius, self.plane, col, orientation)

    def change_tool(self, b: Block) -> None:
        """M6 puts the selected tool in the spindle; M61 Q says which one is there."""
        code = b.m[C.M_GROUP_TOOL][0]
        if code == 61:
            q = b.value("Q")
            if q is None or q < 0 or q != round(q):
                raise BlockError("M61 needs Q with a tool number 0 or more", b.m[C.M_GROUP_TOOL][1])
            self.tool = self.selected_tool = q
        else:
            if self.selected_tool is not None:
                self.tool = self.selected_tool
            self.items.append(Event(b.line, "M6", self.tool))
        tool = self.tools.get(int(self.tool or 0))
        self.tool_diameter = tool.diameter if tool else 0.0

    def tool_length(self, b: Block) -> None:
        """G43 [H], G43.1 (offset from the axis words) and G49."""
        code, col = b.g[C.GROUP_TOOL_LENGTH]
        if code == C.G_49:
            offset = [0.0, 0.0, 0.0]
        elif code == C.G_43_1:
            offset = [b.value(a, 0.0) * self.scale for a in "XYZ"]
        else:
            number = b.value("H", self.tool if self.tool is not None else 0.0)
            if number < 0:
                raise BlockError("Negative tool index used with G43 H", b.col("H"))
            tool = self.tools.get(int(number))
            if self.tools.source is None:
                self.note(b.line, f"G43 H{int(number)}: no tool table given (--tool-table), "
                                  "tool length offset taken as 0")
            elif tool is None and number != 0:
                raise BlockError(f"Tool {int(number)} is not in the tool table "
                                 f"{self.tools.source}", b.col("H") if "H" in b.words else col)
            offset = list(tool.offset) if tool else [0.0, 0.0, 0.0]
        self.tool_offset = offset
        self.offsets.set_tool(offset)

    def tool_table_entry(self, b: Block, l_word: int) -> None:
        """G10 L1 (offsets as given), L10 (so that the current point reads the given
        values), L11 (as L10, in G59.3); R sets the radius."""
        number = round(b.value("P"))
        if number < 0:
            raise BlockError("Invalid tool number", b.col("P"))
        tool = self.tools.entry(number)
        given = {i: b.words[a][0] * self.scale for i, a in enumerate("XYZ") if a in b.words}
        if l_word == 1:
            for axis, v in given.items():
                tool.offset[axis] = v
        elif given:
            # the current point in the destination system (L11: G59.3) without any tool
            # offset, minus the value given, in the system's rotated axes (convert_setup_tool)
            off = self.offsets
            saved_tool, saved_system = off.tool, off.system
            off.tool = [0.0, 0.0, 0.0]
            off.select(8 if l_word == 11 else saved_system)
            here, angle = off.to_program(self.pos), off.rotation[off.system]
            if l_word == 11:
                here = [here[i] + off.axis[i] for i in range(3)]  # G92 does not move a fixture
            off.tool = saved_tool
            off.select(saved_system)
            c, s = math.cos(math.radians(angle)), math.sin(math.radians(angle))
            old = tool.offset
            local = [c * old[0] + s * old[1], -s * old[0] + c * old[1], old[2]]
            for axis, v in given.items():
                local[axis] = here[axis] - v
            tool.offset = [c * local[0] - s * local[1], s * local[0] + c * local[1], local[2]]
        if "R" in b.words:
            tool.diameter = 2.0 * b.words["R"][0] * self.scale
        if self.tool is not None and round(self.tool) == number:
            self.tool_diameter = tool.diameter

    def axis_values(self, b: Block) -> dict:
        s = self.scale
        return {i: b.words[a][0] * s for i, a in enumerate("XYZ") if a in b.words}

    def modal_zero(self, b: Block, code: int) -> None:
        """G10, G28/G30 (and .1), G52, G92 and its variants."""
        off = self.offsets
        if code == C.G_10:
            l_word = int(b.value("L"))
            if l_word in (1, 10, 11):
                self.tool_table_entry(b, l_word)
                return
            p = round(b.value("P"))
            if l_word == 2:
                off.set_work(p, self.axis_values(b), b.value("R"))
            else:
                if "R" in b.words:
                    raise BlockError("R not allowed in G10 L20", b.col("R"))
                off.set_work_here(p, self.axis_values(b), self.pos)
        elif code in (C.G_28, C.G_30):
            self.go_home(b, code)
        elif code in (C.G_28_1, C.G_30_1):
            off.home[code - 1] = list(self.pos)
        elif code == C.G_52:
            off.set_axis(self.axis_values(b))
        elif code == C.G_92:
            off.set_axis_here(self.axis_values(b), self.pos)
        elif code in (C.G_92_1, C.G_92_2):
            off.clear_axis(keep_saved=code == C.G_92_2)
        elif code == C.G_92_3:
            off.restore_axis()

    def set_path_control(self, b: Block) -> None:
        code = b.g[C.GROUP_PATH_CONTROL][0]
        if code == C.G_61:
            self.control = PathControl(PathMode.EXACT_PATH)
        elif code == C.G_61_1:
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

    def go_home(self, b: Block, code: int) -> None:
        """G28/G30: rapid through the programmed point (if any axes are given) to the stored
        home, which is machine 0,0,0 unless G28.1/G30.1 stored another."""
        if self.comp.side is not None:
            raise BlockError("Cannot use G28 or G30 with cutter radius comp", b.g_col(0))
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

    def program_position(self) -> tuple[float, float, float]:
        """The current point in program units and the active system (#5420-#5422)."""
        p, s = self.offsets.to_program(self.pos), self.scale
        return (p[0] / s, p[1] / s, p[2] / s)

    def program_move(self, line: int, point, feed: float | None, control=None) -> None:
        """A straight move to ``point`` (program units): a rapid if feed is None."""
        s = self.scale
        end = self.offsets.to_machine((point[0] * s, point[1] * s, point[2] * s))
        start, self.pos = self.pos, end
        if end != start:
            control = control or self.control
            speed = math.inf if feed is None else feed / 60.0
            self.items.append(Line(start, end, line, speed, control,
                                   "rapid" if feed is None else "line"))

    def target(self, b: Block, machine: bool = False) -> tuple[float, float, float]:
        """End point of a move in machine mm: G90/G91 in the current system, or G53."""
        w, s = b.words, self.scale
        off = self.offsets
        if b.polar:
            return self.polar_target(b, machine)
        if off.rotated and not machine and ("X" in w or "Y" in w):  # else: Z only, unrotated
            p = list(off.to_program(self.pos))
            for i, a in enumerate("XYZ"):
                if a in w:
                    p[i] = p[i] + w[a][0] * s if self.incremental else w[a][0] * s
            return off.to_machine(p)
        x, y, z = self.pos
        if machine:
            o = (0.0, 0.0, 0.0)
        elif self.incremental:
            o = self.pos
        else:
            o = off.origin
        if "X" in w:
            x = w["X"][0] * s + o[0]
        if "Y" in w:
            y = w["Y"][0] * s + o[1]
        if "Z" in w:
            z = w["Z"][0] * s + o[2]
        return x, y, z

    def polar_target(self, b: Block, machine: bool) -> tuple[float, float, float]:
        """End point of a move given by @ and ^ (gcode/polar.py), in machine mm."""
        if machine:
            raise BlockError("Cannot use polar coordinates with G53", polar_col(b))
        x, y, z = self.program_position()
        x, y = polar_xy(b, x, y, self.incremental)
        if "Z" in b.words:
            z = z + b.words["Z"][0] if self.incremental else b.words["Z"][0]
        s = self.scale
        return self.offsets.to_machine((x * s, y * s, z * s))

    def rapid(self, line: int, end) -> None:
        start, self.pos = self.pos, end
        if end != start:
            self.items.append(Line(start, end, line, math.inf, self.control, "rapid"))

    def move_feed(self, b: Block, length: float) -> float:
        """Path speed of a feed move, mm/s: F (mm/min), or in G93 the move's length over the
        1/F minutes it is to take."""
        if not self.inverse_time:
            return self.feed / 60.0
        return length * b.words["F"][0] / 60.0

    def motion(self, b: Block, machine: bool) -> None:
        """The block's motion. The position moves to the programmed end before any check,
        so that a rejected move does not shift the moves after it."""
        code = b.motion
        if self.nurbs is not None and code != C.G_5_2:
            self.nurbs = None
            raise BlockError("G5.2 NURBS block not closed by G5.3 before other motion",
                             b.g_col(C.GROUP_MOTION))
        if code != C.G_5:
            self.g5_tangent = None
        previous, self.motion_mode = self.motion_mode, code
        if self.inverse_time and code not in (C.G_0, C.G_80):
            self.check_inverse_time(b, code)
        if b.polar and code in (C.G_5, C.G_5_1, C.G_5_2):
            # LinuxCNC's spline moves read X and Y only: it ignores polar words there
            raise unsupported(f"polar coordinates with {C.g_name(code)} splines", polar_col(b))
        if code in C.CANNED_CYCLES:
            run_cycle(self, b, code, previous)
            return
        if self.cycle.initial_level is not None:
            self.cycle.initial_level = None  # a motion other than a cycle ends the cycle's memory
        if self.comp.active and code in (C.G_0, C.G_1, C.G_2, C.G_3, C.G_5, C.G_5_1, C.G_5_2):
            self.compensated(b, code, machine)
            return
        if self.exit_start is not None and code in (C.G_2, C.G_3):
            raise BlockError("The move just after exiting cutter compensation mode must be "
                             "straight, not an arc", b.g_col(C.GROUP_MOTION))
        if self.exit_start is not None and code in (C.G_0, C.G_1):
            end = self.target(b, machine)
            self.pos, self.exit_start = self.exit_start, None  # from where the tool is
            if code == C.G_0:
                self.rapid(b.line, end)
                return
            if self.feed == 0.0 and not self.inverse_time:
                raise BlockError("Cannot do g1 with zero feed rate", b.g_col(C.GROUP_MOTION))
            start, self.pos = self.pos, end
            if end != start:
                self.items.append(Line(start, end, b.line, self.move_feed(b, math.dist(start, end)),
                                       self.control))
            return
        if code == C.G_5_2:
            self.nurbs_point(b, b.g_col(C.GROUP_MOTION))
        elif code == C.G_0:
            self.rapid(b.line, self.target(b, machine))
        elif code != C.G_80:
            start, end = self.pos, self.target(b, machine)
            self.pos = end
            if code == C.G_1:
                if self.feed == 0.0 and not self.inverse_time:
                    raise BlockError("Cannot do g1 with zero feed rate", b.g_col(C.GROUP_MOTION))
                if end != start:
                    self.items.append(Line(start, end, b.line, self.move_feed(b, math.dist(start, end))
                                           if self.inverse_time else self.feed / 60.0, self.control))
            elif code in (C.G_2, C.G_3):
                self.arc(b, start, end, code == C.G_2, b.g_col(C.GROUP_MOTION))
            else:
                self.bezier(b, start, end, code == C.G_5_1, b.g_col(C.GROUP_MOTION))

    def check_inverse_time(self, b: Block, code: int) -> None:
        col = b.g_col(C.GROUP_MOTION)
        if code in C.CANNED_CYCLES:
            raise BlockError("Cannot use inverse time feed with canned cycles", col)
        if code not in (C.G_1, C.G_2, C.G_3):
            raise unsupported(f"inverse-time feed with {C.g_name(code)}", col)
        if "F" not in b.words:
            kind = "g1" if code == C.G_1 else "arc"
            raise BlockError(f"F word missing with inverse time {kind} move", col)
        if b.words["F"][0] == 0.0:
            raise BlockError("Cannot do g1 with zero feed rate" if code == C.G_1 else
                             "Cannot make arc with zero feed rate", col)

    def compensated(self, b: Block, code: int, machine: bool) -> None:
        """A move with cutter compensation on: the programmed point moves as programmed,
        the tool's path comes from gcode/comp.py."""
        col = b.g_col(C.GROUP_MOTION)
        if machine:
            raise BlockError("Cannot use G53 with cutter radius comp", col)
        if code not in (C.G_0, C.G_1, C.G_2, C.G_3):
            raise unsupported(f"splines with cutter radius compensation ({C.g_name(code)})", col)
        comp = self.comp
        if comp.first:
            comp.start(self.program_position())
            comp.out = self.pos
        start, end = self.pos, self.target(b, machine)
        self.pos = end
        p_end = self.program_position()
        if code in (C.G_0, C.G_1):
            if code == C.G_1 and self.feed == 0.0 and not self.inverse_time:
                raise BlockError("Cannot do g1 with zero feed rate", col)
            feed = math.inf if code == C.G_0 else self.move_feed(b, math.dist(start, end))
            comp.straight("rapid" if code == C.G_0 else "line", p_end, b.line, feed,
                          self.control, col)
        else:
            self.arc(b, start, end, code == C.G_2, col)

    def arc(self, b: Block, start, end, clockwise: bool, col: int) -> None:
        w = b.words
        has_r = "R" in w
        has_ijk = "I" in w or "J" in w or "K" in w
        if not has_r and not has_ijk:
            raise BlockError("R i j k words all missing for arc", col)
        if has_r and has_ijk:
            raise BlockError("Mixed radius ijk format for arc", col)
        if self.feed == 0.0 and not self.inverse_time:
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
        elif not ("XYZ"[ia] in w or "XYZ"[ib] in w or (b.polar and plane == "G17")):
            raise BlockError(ARC_AXES_MISSING[plane], col)
        s, off = self.scale, self.offsets
        ps, pe = off.to_program(start), off.to_program(end)
        p_start = (ps[ia] / s, ps[ib] / s)
        p_end = (pe[ia] / s, pe[ib] / s)
        if has_r:
            c = r_center(p_start, p_end, w["R"][0], clockwise, self.inch, col)
        else:
            offset = (b.value(first, 0.0), b.value(second, 0.0))
            c = ijk_center(plane, p_start, p_end, offset, self.arc_absolute, self.inch, col)
        center = list(ps)
        center[ia], center[ib] = c[0] * s, c[1] * s
        center = off.to_machine(center)
        turns = round(b.value("P", 1.0))
        rotation = -turns if clockwise else turns
        turn = off.plane_turn(plane)
        feed = self.feed / 60.0
        if self.inverse_time:  # the programmed arc's length over the time F gives
            feed = self.move_feed(b, Arc.from_rotation(start, end, center, plane, rotation,
                                                       b.line, 1.0, self.control, turn).length)
        if self.comp.active:
            p_end = [v / s for v in pe]
            self.comp.arc(clockwise, p_end, c, rotation, b.line, feed, self.control, col)
            return
        self.items.append(Arc.from_rotation(start, end, center, plane, rotation, b.line, feed,
                                            self.control, turn))


    def bezier(self, b: Block, start, end, quadratic: bool, col: int) -> None:
        if self.feed == 0.0:
            raise BlockError("Cannot make arc with zero feed rate", col)
        if self.plane != "G17":
            raise BlockError("Splines must be in the XY plane", col)
        if self.offsets.rotated:
            raise unsupported("splines in a rotated coordinate system (G10 L2 R)", col)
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
        if self.motion_mode != C.G_5_2:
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
    return min(cols) if cols else len(raw.text) - len(raw.text.lstrip()) + 1


def interpret(parsed, filename: str, start=(0.0, 0.0, 0.0),
              options: GcodeOptions | None = None) -> Program:
    """Run the parsed blocks; raise ProgramErrors with the syntax errors and every semantic
    error found (interpretation continues after a bad block of straight-line code)."""
    interp = Interpreter(filename, start, options)
    interp.run(parsed.blocks)
    errors = list(parsed.errors) + interp.errors
    if errors:
        main_first = sorted((e for e in errors if e.spot is None or e.spot.file == filename),
                            key=lambda e: (e.spot.line, e.spot.col) if e.spot else (0, 0))
        raise ProgramErrors(main_first + [e for e in errors if e not in main_first])
    return Program(filename, np.array(interp.start), interp.items, interp.notes, interp.messages)
