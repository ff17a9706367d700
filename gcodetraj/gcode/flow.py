"""O-word control flow and subprograms, as LinuxCNC runs them (interp_o_word.cc).

A file becomes a ``Unit``: its blocks and, found once before anything runs, where each
control line's partner lies (``if`` -> next branch and ``endif``, ``while`` -> ``endwhile``,
``do`` -> its closing ``while``, ``break``/``continue`` -> their loop, ``sub`` -> ``endsub``).
Structure errors (a nested definition, an ``if`` without ``endif`` ...) are found there.

``Flow`` then steps through the blocks of the running frame: the main program, an
``o.. call``-ed subroutine (#1-#30 and unnamed-underscore names local to it) or an ``M98``
subprogram (Fanuc: parameters global, ``L`` repeats, ``M99`` returns). Every run is bounded:
subroutine depth (LinuxCNC's 10 levels) and a block budget for loops, whose error names
the loop that was running.

A program is data: ``o<name> call`` reads ``name.ngc`` only from the subroutine path or the
program's folder, the name must be a plain name, and the file found must lie inside that
folder after symlinks are resolved.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass, field
from pathlib import Path

from gcodetraj.errors import GcodeSemanticError, GcodetrajError, SourceSpot
from gcodetraj.gcode.modal import BlockError

MAX_CALL_DEPTH = 10  # INTERP_SUB_ROUTINE_LEVELS
MAX_ARGS = 30  # INTERP_SUB_PARAMS
LOOP_BLOCK_BUDGET = 2_000_000  # blocks run beyond one pass through the main program
SUB_NAME = re.compile(r"[a-z0-9_][a-z0-9_.\-]*")
OPENERS = ("sub", "if", "while", "do", "repeat")
CLOSERS = {"endsub": "sub", "endif": "if", "endwhile": "while", "endrepeat": "repeat"}
BREAKABLE = ("while", "do")  # LinuxCNC: break and continue only in while and do loops


def split_o_word(o_word: str) -> tuple[str, str]:
    """'o100 sub' -> ('100', 'sub'); 'o<name> call' -> ('<name>', 'call'); 'o1' -> ('1', '')."""
    label, _, command = o_word[1:].partition(" ")
    return label, command


def label_text(label: str) -> str:
    return f"O{label}"


@dataclass
class Unit:
    """One file's blocks and the partners of its control lines (block indices)."""

    file: str
    blocks: list
    subs: dict = field(default_factory=dict)  # label -> index of its 'sub' line
    programs: dict = field(default_factory=dict)  # Fanuc O-number -> index of its 'O1' line
    end: dict = field(default_factory=dict)  # opener or branch -> its closing line
    branch: dict = field(default_factory=dict)  # if/elseif/else -> the next branch line
    start: dict = field(default_factory=dict)  # closer, break, continue -> its opener
    errors: list = field(default_factory=list)


def index_unit(file: str, blocks: list) -> Unit:
    unit = Unit(file, blocks)
    stack: list[tuple[str, str, int]] = []  # (command, label, index)
    last_branch: dict[int, int] = {}  # if index -> its latest branch line

    def error(i: int, message: str) -> None:
        raw = blocks[i]
        col = len(raw.text) - len(raw.text.lstrip()) + 1
        unit.errors.append(GcodeSemanticError(message, SourceSpot(file, raw.line, col, raw.text)))

    for i, raw in enumerate(blocks):
        if unit.errors:  # as LinuxCNC, stop at the first: the rest is read out of context
            return unit
        if raw.o_word is None:
            continue
        label, command = split_o_word(raw.o_word)
        name = label_text(label)
        if command == "":
            if stack:
                error(i, f"Fanuc subprogram {name} must not start inside an O-word block")
            unit.programs.setdefault(label, i)
        elif command == "sub":
            if any(c == "sub" for c, _, _ in stack):
                error(i, "Nested subroutine definition")
                continue
            if stack:
                error(i, f"'{name} sub' must not be defined inside an O-word block")
            if label in unit.subs:
                error(i, f"subroutine {name} is defined twice (first on line "
                         f"{blocks[unit.subs[label]].line})")
            unit.subs.setdefault(label, i)
            stack.append((command, label, i))
        elif command == "while" and stack and stack[-1][:2] == ("do", label):
            _, _, opener = stack.pop()
            unit.end[opener], unit.start[i] = i, opener
        elif command in OPENERS:
            stack.append((command, label, i))
            if command == "if":
                last_branch[i] = i
        elif command in ("elseif", "else"):
            if not stack or stack[-1][:2] != ("if", label):
                error(i, f"'{name} {command}' without a matching '{name} if'")
                continue
            opener = stack[-1][2]
            if blocks[last_branch[opener]].o_word.endswith(" else"):
                error(i, f"'{name} {command}' after '{name} else'")
            unit.branch[last_branch[opener]] = i
            last_branch[opener] = i
            unit.start[i] = opener
        elif command in CLOSERS:
            want = CLOSERS[command]
            if not stack or stack[-1][:2] != (want, label):
                if want == "sub" and not any(c == "sub" for c, _, _ in stack):
                    error(i, "Not in subroutine definition")
                else:
                    error(i, f"'{name} {command}' without a matching '{name} {want}'")
                continue
            _, _, opener = stack.pop()
            unit.end[opener], unit.start[i] = i, opener
            if want == "if":
                unit.branch[last_branch.pop(opener)] = i
                unit.end.update({j: i for j, o in unit.start.items() if o == opener})
        elif command in ("break", "continue"):
            loop = next((j for c, lab, j in reversed(stack) if lab == label), None)
            if loop is None or split_o_word(blocks[loop].o_word)[1] not in BREAKABLE:
                error(i, f"'{name} {command}': no matching while/do label {name}")
                continue
            unit.start[i] = loop
        elif command == "return":
            if not any(c == "sub" for c, _, _ in stack):
                error(i, "Not in subroutine definition")
    for command, label, i in stack:
        closing = {"do": "while"}.get(command, "end" + command)
        error(i, f"'{label_text(label)} {command}' has no matching '{label_text(label)} {closing}'")
    return unit


@dataclass
class Frame:
    unit: Unit
    pc: int  # index of the next block to run
    kind: str = "main"  # "main", "sub" (o.. call) or "m98"
    label: str = ""
    call_spot: SourceSpot | None = None
    saved: dict = field(default_factory=dict)  # #1-#30 of the caller
    saved_locals: dict = field(default_factory=dict)  # the caller's local names
    repeats_left: int = 0  # M98 L
    body: int = 0  # M98: first block of the subprogram
    repeat_counts: dict = field(default_factory=dict)  # 'repeat' line -> passes left


class BudgetExceeded(GcodetrajError):
    """A loop or recursion ran past the block budget."""


class Flow:
    """The frames being run and the O-word lines' effect on them."""

    def __init__(self, interp, main: Unit, subroutine_path=(), program_dir: str | None = None,
                 budget: int = LOOP_BLOCK_BUDGET):
        self.interp = interp
        self.main = main
        self.frames = [Frame(main, 0)]
        self.search = [Path(d) for d in subroutine_path]
        if program_dir is not None:
            self.search.append(Path(program_dir))
        self.files: dict[str, Unit] = {}  # sub name -> the unit read from name.ngc
        self.return_value = 0.0
        self.value_returned = False
        self.budget = len(main.blocks) + budget
        self.steps = 0
        self.loop_spot: SourceSpot | None = None  # the latest loop that jumped back

    # ---- stepping ----------------------------------------------------------------------

    def next_block(self):
        """The next block to run and its frame, or None at the end of the program."""
        while True:
            frame = self.frames[-1]
            if frame.pc < len(frame.unit.blocks):
                raw = frame.unit.blocks[frame.pc]
                frame.pc += 1
                self.steps += 1
                if self.steps > self.budget:
                    self._over_budget(raw, frame)
                return raw, frame
            if frame.kind == "main":
                return None
            spot = frame.call_spot
            self.frames.pop()
            raise GcodeSemanticError(
                f"subroutine {label_text(frame.label)} ran off the end of "
                f"{frame.unit.file} without {'M99' if frame.kind == 'm98' else 'endsub'}", spot)

    def _over_budget(self, raw, frame) -> None:
        spot = self.loop_spot or SourceSpot(frame.unit.file, raw.line, 1, raw.text)
        raise BudgetExceeded(
            f"the program ran {self.budget - len(self.main.blocks):,} blocks beyond one pass "
            "through it; the loop or recursion here does not seem to end", spot)

    def _jump_back(self, frame: Frame, target: int) -> None:
        raw = frame.unit.blocks[target]
        self.loop_spot = SourceSpot(frame.unit.file, raw.line, 1, raw.text)
        frame.pc = target

    # ---- O-word lines ------------------------------------------------------------------

    def o_line(self, raw, frame: Frame) -> None:
        label, command = split_o_word(raw.o_word)
        unit, i = frame.unit, frame.pc - 1
        if command == "":
            return  # a Fanuc program number met in the flow: LinuxCNC runs on into it
        if command == "sub":
            if frame.kind == "main":
                frame.pc = unit.end[i] + 1  # a definition: skip it
            return
        if command in ("endsub", "return"):
            self._return(raw, frame, command)
        elif command == "call":
            self._call(raw, frame, label)
        elif command == "if":
            if self._test(raw):
                return
            j = unit.branch[i]
            while True:
                _, kind = split_o_word(unit.blocks[j].o_word)
                if kind == "elseif" and not self._test(unit.blocks[j]):
                    j = unit.branch[j]
                    continue
                frame.pc = j + 1
                return
        elif command in ("elseif", "else"):
            frame.pc = unit.end[i] + 1  # the branch before it ran
        elif command == "while":
            opener = unit.start.get(i)
            if opener is not None:  # the end of a do ... while
                if self._test(raw):
                    self._jump_back(frame, opener + 1)
            elif not self._test(raw):
                frame.pc = unit.end[i] + 1
        elif command == "endwhile" or command == "endrepeat":
            self._jump_back(frame, unit.start[i])
        elif command == "repeat":
            left = frame.repeat_counts.get(i)
            if left is None:
                left = round(self._arg(raw))
            if left > 0:
                frame.repeat_counts[i] = left - 1
            else:
                frame.repeat_counts.pop(i, None)
                frame.pc = unit.end[i] + 1
        elif command == "break":
            frame.pc = unit.end[unit.start[i]] + 1
        elif command == "continue":
            loop = unit.start[i]
            _, kind = split_o_word(unit.blocks[loop].o_word)
            self._jump_back(frame, unit.end[loop] if kind == "do" else loop)  # the test again
        # 'do' and 'endif' only mark places

    def _arg(self, raw) -> float:
        if not raw.o_args:
            raise BlockError(f"'{raw.o_word}' needs a value in [ ]", 1)
        return self.interp.evaluate_o(raw.o_args[0])

    def _test(self, raw) -> bool:
        return self._arg(raw) != 0.0

    # ---- calls and returns -------------------------------------------------------------

    def _call(self, raw, frame: Frame, label: str) -> None:
        if len(raw.o_args) > MAX_ARGS:
            raise BlockError("Too many subroutine parameters", 1)
        args = [self.interp.evaluate_o(a) for a in raw.o_args]
        unit, start = self._find_sub(label, frame)
        if len(self.frames) > MAX_CALL_DEPTH:
            raise BlockError("Too many subroutine levels", 1)
        params = self.interp.params
        saved = {n: params.numbered.pop(n) for n in range(1, MAX_ARGS + 1) if n in params.numbered}
        for n, value in enumerate(args, start=1):
            params.numbered[n] = value
        callee = Frame(unit, start + 1, "sub", label,
                       SourceSpot(frame.unit.file, raw.line, 1, raw.text), saved, params.locals)
        params.locals = {}
        self.return_value, self.value_returned = 0.0, False
        self.frames.append(callee)

    def _find_sub(self, label: str, frame: Frame) -> tuple[Unit, int]:
        for unit in (frame.unit, self.main):
            if label in unit.subs:
                return unit, unit.subs[label]
        if not label.startswith("<"):
            raise BlockError("Unknown oword number", 1)
        name = label[1:-1]
        unit = self.files.get(name)
        if unit is None:
            unit = self.files[name] = self._read_sub_file(name)
        if label not in unit.subs:
            raise BlockError(f"{unit.file} does not define 'o<{name}> sub'", 1)
        return unit, unit.subs[label]

    def _read_sub_file(self, name: str) -> Unit:
        path = find_subroutine_file(name, self.search)
        from gcodetraj.gcode.parse import parse_program
        from gcodetraj.gcode.source import read_text

        text = read_text(path)
        parsed = parse_program(text, str(path))
        unit = index_unit(str(path), parsed.blocks)
        errors = parsed.errors + unit.errors
        if errors:
            raise errors[0]
        return unit

    def _return(self, raw, frame: Frame, command: str) -> None:
        if frame.kind == "m98":
            raise BlockError("Fanuc 'O....' subroutine definition must end with 'M99'", 1)
        if frame.kind == "main":
            raise BlockError("Not in subroutine definition", 1)
        if raw.o_args:
            self.return_value, self.value_returned = self.interp.evaluate_o(raw.o_args[0]), True
        self._pop_sub(frame)

    def _pop_sub(self, frame: Frame) -> None:
        params = self.interp.params
        for n in range(1, MAX_ARGS + 1):
            params.numbered.pop(n, None)
        params.numbered.update(frame.saved)
        params.locals = frame.saved_locals
        self.frames.pop()

    # ---- M98 / M99 ---------------------------------------------------------------------

    def m98(self, block, frame: Frame, raw) -> None:
        p = block.value("P")
        if p is None:
            raise BlockError("M98 needs a P word: the number of the O program to call",
                             block.first_col)
        label = str(round(p))
        start = self.main.programs.get(label, frame.unit.programs.get(label))
        if start is None:
            raise BlockError(f"M98 P{label}: no 'O{label}' subprogram in this file", block.col("P"))
        times = round(block.value("L", 1.0))
        if times <= 0:
            return
        if len(self.frames) > MAX_CALL_DEPTH:
            raise BlockError("Too many subroutine levels", block.first_col)
        unit = self.main if label in self.main.programs else frame.unit
        self.frames.append(Frame(unit, start + 1, "m98", label,
                                 SourceSpot(frame.unit.file, raw.line, 1, raw.text),
                                 repeats_left=times - 1, body=start + 1))

    def m99(self, block, frame: Frame) -> None:
        if frame.kind == "main":
            raise BlockError("M99 in the main program repeats it for ever, which a setpoint "
                             "table cannot hold", block.first_col)
        if frame.kind == "sub":
            raise BlockError("'O.... endsub' or 'O.... return' must follow 'O.... sub' "
                             "subroutine definition", block.first_col)
        if frame.repeats_left > 0:
            frame.repeats_left -= 1
            self._jump_back(frame, frame.body)
        else:
            self.frames.pop()


def find_subroutine_file(name: str, search: list[Path]) -> Path:
    """``name.ngc`` in the first folder of ``search`` that has it; a name that is not a plain
    file name, or a file that resolves outside its folder, is refused."""
    if not SUB_NAME.fullmatch(name) or name in (".", "..") or ".." in name:
        raise BlockError(f"o<{name}>: a subroutine name must be a plain name (letters, digits, "
                         "'_', '-', '.'), not a path", 1)
    for folder in search:
        candidate = folder / f"{name}.ngc"
        if not candidate.is_file():
            continue
        real, home = Path(os.path.realpath(candidate)), Path(os.path.realpath(folder))
        if not real.is_relative_to(home):
            raise BlockError(f"o<{name}>: {candidate} leads outside {folder} (a symlink); "
                             "refused", 1)
        return candidate
    where = ", ".join(str(f) for f in search) or "no folder"
    raise BlockError(f"Unable to open file <{name}.ngc>: not found in {where} "
                     "(give --subroutine-path DIR)", 1)
