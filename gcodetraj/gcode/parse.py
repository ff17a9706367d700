"""Stage 1: text -> blocks. Entry call: ``parse_program(text, filename) -> ParsedProgram``.

The language is defined by ``grammars/rs274ngc.lark`` (one line, LinuxCNC dialect). Most CAM
lines hold only plain numeric words, so a fast path reads them with regexes assembled from
the grammar's own terminals; every line it does not fully accept goes through lark, which
gives the same RawBlock (tests/test_parse.py checks both paths agree on the whole corpus).
"""

from __future__ import annotations

import contextlib
import functools
import gc
import re
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

from lark import Lark, Token, UnexpectedCharacters, UnexpectedToken
from lark.exceptions import VisitError
from lark.visitors import Transformer_NonRecursive

from gcodetraj.errors import GcodeSyntaxError, SourceSpot
from gcodetraj.gcode.expr import (
    MAX_PARAMETER,
    Atan,
    Binary,
    Exists,
    Expr,
    Function,
    Negate,
    Parameter,
    as_expr,
    parameter_index,
)

GRAMMAR_FILE = "rs274ngc.lark"
MAX_LINE_CHARS = 255  # LinuxCNC's LINELEN; it also keeps every literal within float range
BLANKS = " \t\r"


@dataclass(slots=True)
class RawWord:
    letter: str  # upper case
    value: float | Expr
    col: int  # 1-based column of the letter


@dataclass(slots=True)
class Assignment:
    target: int | str  # #12 -> 12, #<Name> -> "name"
    value: float | Expr
    col: int  # 1-based column of '#'


@dataclass(slots=True)
class RawBlock:
    line: int  # 1-based
    text: str  # the line, without its line break
    block_delete: bool = False
    line_number: float | None = None
    words: list[RawWord] = field(default_factory=list)
    assignments: list[Assignment] = field(default_factory=list)
    comments: list[str] = field(default_factory=list)  # text inside ( ) or after ;
    o_word: str | None = None  # e.g. "o100 sub", "o<name> call", "o1" (Fanuc program)
    o_args: list = field(default_factory=list)  # the [expressions] after an O-word command
    percent: bool = False


@dataclass(slots=True)
class ParsedProgram:
    blocks: list[RawBlock]
    errors: list[GcodeSyntaxError]


def parse_program(text: str, filename: str) -> ParsedProgram:
    """Parse every line; each bad line gives one GcodeSyntaxError and no block.

    Blank lines give no block. When the program opens with a '%' line, LinuxCNC stops
    reading at the next '%' line, and so does this.
    """
    blocks: list[RawBlock] = []
    errors: list[GcodeSyntaxError] = []
    fast = _fast_reader()
    with _gc_paused():
        for number, line in enumerate(text.replace("\r\n", "\n").split("\n"), start=1):
            if not line or (line[0] in BLANKS and not line.strip(BLANKS)):
                continue  # blank
            try:
                block = fast(line, number) or parse_line(line, number, filename)
            except GcodeSyntaxError as e:
                errors.append(e.with_traceback(None))  # a value now: keep no frames alive
                continue
            blocks.append(block)
            if block.percent and blocks[0].percent and len(blocks) > 1:
                break
    return ParsedProgram(blocks, errors)


@contextlib.contextmanager
def _gc_paused():
    """Building ~5 objects a line makes the cyclic collector rescan the growing block list
    over and over (half the parse time). Blocks form no cycles; any other garbage is
    collected when the collector resumes."""
    was_enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was_enabled:
            gc.enable()


def parse_line(text: str, line: int, filename: str) -> RawBlock:
    """Parse one line (no line break) with the full grammar."""
    if len(text) > MAX_LINE_CHARS:
        raise GcodeSyntaxError(
            f"line is {len(text)} characters long; LinuxCNC reads at most {MAX_LINE_CHARS}",
            SourceSpot(filename, line, MAX_LINE_CHARS + 1, text[: MAX_LINE_CHARS + 1]),
        )
    # Errors are raised outside the except clauses, so that they carry no lark context.
    try:
        tree = _grammar().parse(text)
    except (UnexpectedCharacters, UnexpectedToken) as e:
        col, message = _explain(e, text)
    else:
        builder = _BlockBuilder(filename, line, text)
        try:
            block = builder.transform(tree)
        except VisitError as e:
            error = e.orig_exc
        else:
            if not builder.out_of_range:
                return block
            error = next(iter(builder.out_of_range.values()))
        raise error
    raise GcodeSyntaxError(message, SourceSpot(filename, line, col, text))


def build_grammar(strict: bool = False) -> Lark:
    """A new LALR parser for one line. strict=True also proves the grammar has no
    terminal collisions or conflicts (it needs the interegular package).

    Positions come from the tokens, so rules carry none: propagate_positions=True would
    make every lark parse 1.8 times slower for nothing. The built tables are cached by lark
    (keyed by the grammar's hash, in the temp folder) so that check and parse start fast.
    """
    return Lark(
        _grammar_text(),
        parser="lalr",
        cache=not strict,
        propagate_positions=False,
        maybe_placeholders=True,
        strict=strict,
        g_regex_flags=re.ASCII,  # case folding must not map 'ſ' to 's'
    )


@functools.cache
def _grammar() -> Lark:
    return build_grammar()


def _grammar_text() -> str:
    packaged = resources.files("gcodetraj") / "grammars" / GRAMMAR_FILE
    if packaged.is_file():
        return packaged.read_text(encoding="utf-8")
    # A source checkout keeps the grammar at the top of the tree (the wheel moves it in).
    checkout = Path(__file__).resolve().parents[2] / "grammars" / GRAMMAR_FILE
    return checkout.read_text(encoding="utf-8")


def _unblank(text: str) -> str:
    return text.replace(" ", "").replace("\t", "").replace("\r", "")


def _to_float(text: str) -> float:
    try:
        return float(text)
    except ValueError:  # blanks inside the number
        return float(_unblank(text))


# ---------------------------------------------------------------------------- fast path


@functools.cache
def _fast_reader():
    """A reader for lines of plain numeric words, comments, optional '/' and N, built
    from the grammar's terminals. It returns None for any other line."""
    t = {name: _grammar().get_terminal(name).pattern.to_regexp() for name in (
        "WS", "SLASH", "N_LETTER", "LINE_NUMBER", "LETTER", "PLUS", "MINUS", "NUMBER",
        "COMMENT", "SEMI_COMMENT")}
    ws = f"(?:{t['WS']})?"
    head = re.compile(
        f"{ws}(?P<slash>{t['SLASH']})?{ws}(?:{t['N_LETTER']}{ws}(?P<n>{t['LINE_NUMBER']}))?",
        re.ASCII,
    )
    # Groups 1-3 are a word; "other" is anything the fast path leaves to lark.
    item = re.compile(
        f"{ws}(?:(?P<letter>{t['LETTER']}){ws}(?P<sign>{t['PLUS']}|{t['MINUS']})?{ws}"
        f"(?P<num>{t['NUMBER']})|(?P<comment>{t['COMMENT']})|(?P<semi>{t['SEMI_COMMENT']})"
        f"|(?P<other>.)|$)",
        re.ASCII | re.DOTALL,
    )
    match_head = head.match
    find_items = item.finditer

    def read(text: str, line: int) -> RawBlock | None:
        if len(text) > MAX_LINE_CHARS:
            return None
        h = match_head(text)
        words: list[RawWord] = []
        comments: list[str] = []
        for m in find_items(text, h.end()):
            kind = m.lastgroup
            if kind == "num":
                letter, sign, num = m.group(1, 2, 3)
                value = _to_float(num)
                words.append(RawWord(letter.upper(), -value if sign == "-" else value,
                                     m.start(1) + 1))
            elif kind == "comment":
                comments.append(m.group(kind)[1:-1])
            elif kind == "semi":
                comments.append(m.group(kind)[1:])
            elif kind == "other":
                return None
        n = h.group("n")
        return RawBlock(line, text, h.group("slash") is not None,
                        None if n is None else _to_float(n), words, [], comments)

    return read


# ---------------------------------------------------------------------------- lark path


@dataclass(slots=True)
class _OArg:
    value: float | Expr


class _BlockBuilder(Transformer_NonRecursive):
    """Turns one line's parse tree into a RawBlock (non-recursive: trees may be deep)."""

    def __init__(self, filename: str, line: int, text: str):
        super().__init__()
        self.filename = filename
        self.line = line
        self.text = text
        # #n with n out of range, by id of its Parameter: an error unless EXISTS[] tests it
        self.out_of_range: dict[int, GcodeSyntaxError] = {}

    def _spot(self, token: Token) -> SourceSpot:
        return SourceSpot(self.filename, self.line, token.column, self.text)

    def NUMBER(self, token: Token) -> float:
        return _to_float(token)

    LINE_NUMBER = NUMBER

    def NAME(self, token: Token) -> str:
        # LinuxCNC drops blanks and folds case outside comments, names included.
        name = _unblank(token[1:-1]).lower()
        if not name:
            raise GcodeSyntaxError("a name between < > must not be blank", self._spot(token))
        return name

    def percent_line(self, _children) -> RawBlock:
        return RawBlock(self.line, self.text, percent=True)

    def block(self, children) -> RawBlock:
        slash, line_number, *items = children
        b = RawBlock(self.line, self.text, slash is not None, line_number)
        for item in items:
            if isinstance(item, RawWord):
                b.words.append(item)
            elif isinstance(item, Assignment):
                b.assignments.append(item)
            else:
                b.comments.append(item)
        return b

    def o_block(self, children) -> RawBlock:
        slash, line_number, (o_word, args, comments) = children
        return RawBlock(self.line, self.text, slash is not None, line_number,
                        comments=comments, o_word=o_word, o_args=args)

    def line_number(self, children) -> float:
        return children[1]

    def word(self, children) -> RawWord:
        letter, value = children
        return RawWord(letter.upper(), value, letter.column)

    def assignment(self, children) -> Assignment:
        hash_, target, value = children
        if isinstance(target, float):
            target = self._literal_index(hash_, target)
        return Assignment(target, value, hash_.column)

    def remark(self, children) -> str:
        (token,) = children
        return token[1:] if token.type == "SEMI_COMMENT" else token[1:-1]

    def o_arg(self, children) -> _OArg:
        return _OArg(children[0])

    def o_word(self, children) -> tuple[str, list, list[str]]:
        o_letter, label, command, *rest = children
        if isinstance(label, float):
            index = round(label)
            if index != label:
                raise GcodeSyntaxError("an O-word number must be an integer",
                                       self._spot(o_letter))
            label = str(index)
        else:
            label = f"<{label}>"
        comments = [r for r in rest if isinstance(r, str)]
        args = [r.value for r in rest if isinstance(r, _OArg)]
        if command is None:
            return f"o{label}", args, comments
        return f"o{label} {command.lower()}", args, comments

    def binary(self, children) -> Binary:
        left, op, right = children
        return Binary(op.upper(), as_expr(left), as_expr(right), self._spot(op))

    def sign(self, children) -> float | Expr:
        op, value = children
        if op == "+":
            return value
        return -value if isinstance(value, float) else Negate(value)

    def param(self, children) -> Parameter:
        hash_, key = children
        if isinstance(key, float) and parameter_index(key) is None and key == round(key):
            param = Parameter(int(key), self._spot(hash_))  # EXISTS[] gives 0 for it
            self.out_of_range[id(param)] = self._index_error(hash_)
            return param
        if isinstance(key, float):
            key = self._literal_index(hash_, key)
        return Parameter(key, self._spot(hash_))

    def func(self, children) -> Function:
        name, arg = children
        return Function(name.upper(), as_expr(arg), self._spot(name))

    def atan(self, children) -> Atan:
        _name, y, _slash, x = children
        return Atan(as_expr(y), as_expr(x))

    def exists(self, children) -> Exists:
        _name, param = children
        self.out_of_range.pop(id(param), None)
        return Exists(param)

    def _literal_index(self, hash_: Token, value: float) -> int:
        index = parameter_index(value)
        if index is None:
            raise self._index_error(hash_)
        return index

    def _index_error(self, hash_: Token) -> GcodeSyntaxError:
        return GcodeSyntaxError(f"a parameter number must be an integer from 1 to {MAX_PARAMETER}",
                                self._spot(hash_))


# ---------------------------------------------------------------------------- messages

_O_COMMANDS = ("sub, endsub, call, do, while, endwhile, repeat, endrepeat, if, elseif, else, "
               "endif, break, continue, return")


def _explain(e: UnexpectedCharacters | UnexpectedToken, text: str) -> tuple[int, str]:
    """Column and message for a lark error, in the words of a G-code programmer."""
    if isinstance(e, UnexpectedToken):
        expected = set(e.expected)
        if e.token.type == "$END":
            col, found = len(text.rstrip(BLANKS)) + 1, ""
        else:
            col, found = e.token.column, str(e.token).rstrip(BLANKS)
    else:
        expected = set(e.allowed or ())
        col, found = e.column, text[e.column - 1]
    expected = {"$END" if name == "<END-OF-FILE>" else name for name in expected}
    last = _last_token(e)
    after = str(last) if last is not None else text[: col - 1].rstrip(BLANKS)[-1:]
    what = _show(found)

    if found == "(":  # no comment could be read here
        close, nested = text.find(")", col), text.find("(", col)
        if close == -1:
            return col, "unclosed comment: '(' without ')'"
        if -1 < nested < close:
            return nested + 1, "nested comment: '(' inside a comment"
    if found.startswith(")"):
        return col, "')' without a matching '('"
    if "LINE_NUMBER" in expected:
        return col, f"expected a line number after 'N', found {what}"
    if "O_COMMAND" in expected:
        return col, f"expected an O-word command ({_O_COMMANDS}), found {what}"
    if "NAME" in expected:
        owner = "an O-word" if last is not None and last.type == "O_LETTER" else "a parameter"
        return col, f"expected {owner} number or <name> after '{after}', found {what}"
    if "NUMBER" in expected:
        if last is not None and last.type == "LETTER":
            return col, f"expected a number after '{after.upper()}', found {what}"
        return col, f"expected a value after '{after}', found {what}"
    if "EQUAL" in expected:
        return col, f"expected '=' after the parameter, found {what}"
    if "LETTER" in expected:
        return col, _unexpected_item(found)
    if "RSQB" in expected:
        if not found:
            return col, "unclosed '[': expected ']'"
        return col, f"expected an operator or ']', found {what}"
    if "SLASH" in expected:
        return col, f"ATAN takes two arguments, ATAN[y]/[x]: expected '/', found {what}"
    if "COMMENT" in expected:
        return col, f"only [arguments] and comments may follow an O-word command, found {what}"
    if "LSQB" in expected:
        return col, f"expected '[' after '{after}', found {what}"
    if "HASH" in expected:
        return col, f"expected a parameter such as #<name> after '{after}', found {what}"
    if expected == {"$END"}:
        return col, f"'%' must be alone on its line, found {what}"
    return col, f"unexpected {what}"


def _last_token(e: UnexpectedCharacters | UnexpectedToken) -> Token | None:
    """The token read just before the error, if the parser still holds it as a token."""
    stack = getattr(e.state, "value_stack", None)
    last = stack[-1] if stack else None
    return last if isinstance(last, Token) else None


def _unexpected_item(found: str) -> str:
    """Message for something that cannot start a word, a comment or an assignment."""
    c = found[:1]
    if c in ("N", "n"):
        return "a line number (N word) must come first on the line"
    if c in ("O", "o"):
        return "an O-word must come first on the line"
    if c.isascii() and (c.isdigit() or c == "."):
        return f"the number {_show(found)} has no letter before it"
    if c in ("+", "-", "*", "/"):
        return f"unexpected {_show(found)}: operators belong inside [ ], as in X[1+2]"
    return f"bad character {_show(c)}"


def _show(found: str) -> str:
    if not found:
        return "end of line"
    c = found[0]
    if len(found) == 1 and not (c.isascii() and c.isprintable()):
        return "U+FFFD (an undecodable byte)" if c == "\ufffd" else f"U+{ord(c):04X}"
    return repr(found if len(found) <= 20 else found[:20] + "...")
