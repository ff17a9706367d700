"""Stage 1, text -> blocks: grammar, fast path vs lark path, messages, expressions, corpus."""

from __future__ import annotations

import importlib.util
import json
import math
import os
import random
import time
from pathlib import Path

import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from gcodetraj.errors import GcodeSemanticError, GcodeSyntaxError, GcodetrajError, SourceSpot
from gcodetraj.gcode.expr import FUNCTION_NAMES, OPERATORS, Binary, Expr, Function, format_number
from gcodetraj.gcode.parse import (
    MAX_LINE_CHARS,
    Assignment,
    RawBlock,
    RawWord,
    _fast_reader,
    _grammar,
    _grammar_text,
    build_grammar,
    parse_line,
    parse_program,
)


def _script(name: str):
    """A module from a script beside this file (tests/ is no package; pytest runs with
    --import-mode=importlib, which puts nothing on sys.path)."""
    spec = importlib.util.spec_from_file_location(name, Path(__file__).with_name(f"{name}.py"))
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


regen = _script("regen_fixtures")
REPO = regen.REPO
PROGRAM_SUFFIXES = {".ngc", ".nc", ".gcode"}
TIGER = Path("cam/CauldronDevelopmentLLC__CAMotics/examples/tiger/tiger.nc")


def corpus_root() -> Path:
    """shared/corpus beside the repository, or GCODETRAJ_CORPUS."""
    return Path(os.environ.get("GCODETRAJ_CORPUS", REPO.parent / "shared" / "corpus"))


def corpus_programs() -> list[Path]:
    root = corpus_root()
    if not root.is_dir():
        pytest.skip(f"no corpus at {root}")
    return sorted(p for p in root.rglob("*") if p.is_file() and p.suffix in PROGRAM_SUFFIXES)


def read_program(path: Path) -> str:
    return path.read_bytes().decode("utf-8", errors="replace")


def one(line: str) -> RawBlock:
    parsed = parse_program(line, "t.ngc")
    assert parsed.errors == []
    (block,) = parsed.blocks
    return block


def error_of(line: str) -> GcodeSyntaxError:
    parsed = parse_program(line, "t.ngc")
    assert parsed.blocks == []
    (error,) = parsed.errors
    return error


def value_of(line: str, params: dict | None = None) -> float:
    """The value of the single word of ``line``."""
    (word,) = one(line).words
    if isinstance(word.value, Expr):
        return word.value.evaluate(params or {})
    return word.value


def evaluate_all(blocks: list[RawBlock], params: dict) -> None:
    """Evaluate every expression; only tool errors may come out."""
    for block in blocks:
        for item in block.words + block.assignments:
            if isinstance(item.value, Expr):
                try:
                    assert math.isfinite(item.value.evaluate(params))
                except GcodetrajError:
                    pass


# ------------------------------------------------------------------ golden files


@pytest.mark.parametrize("source", regen.inputs("parse"), ids=lambda p: p.stem)
def test_golden_fixture(source: Path):
    expected = json.loads(regen.expected_path(source).read_text(encoding="utf-8"))
    assert regen.parse_stage(source) == expected


def test_fixtures_exist():
    stems = {p.stem for p in regen.inputs("parse")}
    assert stems >= {"words", "expressions", "oword", "percent", "errors"}


# ------------------------------------------------------------------ grammar


def test_grammar_has_no_collisions_or_conflicts():
    pytest.importorskip("interegular")
    build_grammar(strict=True)


def _alternatives(*terminals: str) -> set[str]:
    """The words a grammar terminal stands for (a string, or a regex of alternatives)."""
    return {word.upper() for t in terminals
            for word in _grammar().get_terminal(t).pattern.value.split("|")}


def test_grammar_and_evaluator_know_the_same_functions_and_operators():
    assert _alternatives("FUNC") == FUNCTION_NAMES
    operators = ("POWER", "STAR", "SLASH", "MOD", "PLUS", "MINUS", "COMPARE_OP", "LOGIC_OP")
    assert _alternatives(*operators) == OPERATORS


@pytest.mark.parametrize("name", sorted(FUNCTION_NAMES))
def test_every_function_parses_and_evaluates(name: str):
    (word,) = one(f"X{name.lower()}[0.5]").words
    assert isinstance(word.value, Function) and word.value.name == name
    assert math.isfinite(word.value.evaluate({}))


@pytest.mark.parametrize("op", sorted(OPERATORS))
def test_every_operator_parses_and_evaluates(op: str):
    (word,) = one(f"X[3 {op.lower()} 2]").words
    assert isinstance(word.value, Binary) and word.value.op == op
    assert math.isfinite(word.value.evaluate({}))


def test_grammar_is_read_from_the_source_tree():
    assert _grammar_text() == (REPO / "grammars" / "rs274ngc.lark").read_text(encoding="utf-8")


# ------------------------------------------------------------------ words


def test_blanks_inside_numbers_and_between_letter_and_number():
    assert one("G 1 X 1 . 5").words == [RawWord("G", 1.0, 1), RawWord("X", 1.5, 5)]
    assert one("X1 2 3.4 5").words == [RawWord("X", 123.45, 1)]
    assert one("Y\t-\t2").words == [RawWord("Y", -2.0, 1)]


def test_number_shapes_from_the_corpus():
    words = one("g1 x75. y.5 z-0.0 f+1 s-.25").words
    assert [(w.letter, w.value) for w in words] == [
        ("G", 1.0), ("X", 75.0), ("Y", 0.5), ("Z", 0.0), ("F", 1.0), ("S", -0.25)]
    assert math.copysign(1.0, words[3].value) == -1.0


def test_glued_words_and_comment_between_words():
    block = one("G21 G90 ( G64 ) G40G43H1")
    assert [(w.letter, w.value, w.col) for w in block.words] == [
        ("G", 21.0, 1), ("G", 90.0, 5), ("G", 40.0, 17), ("G", 43.0, 20), ("H", 1.0, 23)]
    assert block.comments == [" G64 "]


def test_line_number_block_delete_and_comments():
    block = one("/ N4567.789 M0 (MSG, change tool) ; rest")
    assert block.block_delete is True
    assert block.line_number == 4567.789
    assert block.words == [RawWord("M", 0.0, 13)]
    assert block.comments == ["MSG, change tool", " rest"]


def test_no_exponent_e_is_a_word():
    assert [(w.letter, w.value) for w in one("G1 X1e400").words] == [
        ("G", 1.0), ("X", 1.0), ("E", 400.0)]


def test_long_numbers_stay_finite():
    assert value_of("X99999999999999999999") == 1e20
    # The line limit is what keeps every literal finite.
    assert math.isfinite(value_of("X" + "9" * (MAX_LINE_CHARS - 1)))


def test_polar_words():
    assert [(w.letter, w.value) for w in one("g1 @-.0025 ^4.5").words] == [
        ("G", 1.0), ("@", -0.0025), ("^", 4.5)]


def test_lines_crlf_blank_and_line_numbers():
    parsed = parse_program("G0 X1\r\n\r\n   \n\tG1 Y2 \r\n", "t.ngc")
    assert parsed.errors == []
    assert [(b.line, b.text) for b in parsed.blocks] == [(1, "G0 X1"), (4, "\tG1 Y2 ")]


def test_percent_ends_a_program_that_starts_with_percent():
    parsed = parse_program("%\nG0 X1\n%\nnot g-code !\n", "t.ngc")
    assert parsed.errors == []
    assert [b.percent for b in parsed.blocks] == [True, False, True]


def test_percent_not_first_does_not_end_the_program():
    parsed = parse_program("G0 X1\n%\nG1 X2\n", "t.ngc")
    assert [b.line for b in parsed.blocks] == [1, 2, 3]


def test_assignments():
    block = one("#1=2 #<Scale Factor> = -#1 #<_g>=[1]")
    assert [(a.target, a.col) for a in block.assignments] == [(1, 1), ("scalefactor", 6), ("_g", 28)]
    assert block.assignments[0] == Assignment(1, 2.0, 1)
    assert block.assignments[1].value.evaluate({1: 2.0}) == -2.0
    assert block.assignments[2].value == 1.0


def test_o_words_are_parsed_for_the_interpreter_to_reject():
    assert one("o<FlowSnake> call [3] (c) [.25]").o_word == "o<flowsnake> call"
    assert one("O100 REPEAT [800]").o_word == "o100 repeat"
    block = one("N5 o101 while [#1 LT 10] ; loop")
    assert (block.o_word, block.line_number, block.comments) == ("o101 while", 5.0, [" loop"])


# ------------------------------------------------------------------ errors


@pytest.mark.parametrize(
    "line, col, message",
    [
        ("G1 X", 5, "expected a number after 'X', found end of line"),
        ("G1 XY1", 5, "expected a number after 'X', found 'Y'"),
        ("G1 X1 (unclosed", 7, "unclosed comment: '(' without ')'"),
        ("G1 (a (b) c)", 7, "nested comment: '(' inside a comment"),
        ("X1 )", 4, "')' without a matching '('"),
        ("G1 X1 N5", 7, "a line number (N word) must come first on the line"),
        ("G1 X1 O5", 7, "an O-word must come first on the line"),
        ("#1 5", 5, "expected '=' after the parameter, found end of line"),
        ("G1 X[1+", 8, "expected a value after '+', found end of line"),
        ("G1 X[1 2", 9, "unclosed '[': expected ']'"),
        ("G1 X[1 EQ ]", 11, "expected a value after 'EQ', found ']'"),
        ("G1 X[ATAN[1]]", 13, "ATAN takes two arguments, ATAN[y]/[x]: expected '/', found ']'"),
        ("G1 X[SIN 30]", 10, "expected '[' after 'SIN', found '30'"),
        ("o100 bogus", 6, "expected an O-word command (sub, endsub, call,"),
        ("o100 sub x", 10, "only [arguments] and comments may follow an O-word command"),
        ("% x", 3, "'%' must be alone on its line, found 'x'"),
        ("G1 X1 !", 7, "bad character '!'"),
        ("G1 X1.5.3", 8, "the number '.3' has no letter before it"),
        ("#1=2+3", 5, "unexpected '+': operators belong inside [ ]"),
        ("G1 X-2**2", 7, "unexpected '**': operators belong inside [ ]"),
        ("#0=1", 1, "a parameter number must be an integer from 1 to 5601"),
        ("G1 X#5602", 5, "a parameter number must be an integer from 1 to 5601"),
        ("#1.5=1", 1, "a parameter number must be an integer from 1 to 5601"),
        ("##1=1", 2, "expected a parameter number or <name> after '#', found '#'"),
        ("o1.5 sub", 1, "an O-word number must be an integer"),
        ("X#< \t>", 3, "a name between < > must not be blank"),
        ("N.5 G1", 2, "expected a line number after 'N', found '.5'"),
        ("G1 X\x00", 5, "expected a number after 'X', found U+0000"),
        ("G1 X1 \ufffd", 7, "bad character U+FFFD (an undecodable byte)"),
    ],
)
def test_syntax_error_message_and_column(line: str, col: int, message: str):
    error = error_of(line)
    assert isinstance(error, GcodeSyntaxError)
    assert error.message.startswith(message)
    assert error.spot == SourceSpot("t.ngc", 1, col, line)


def test_error_prints_like_a_compiler():
    error = parse_program("G0 X0\nG1 X\n", "part.nc").errors[0]
    assert str(error) == (
        "part.nc:2:5: error: expected a number after 'X', found end of line\n"
        "    G1 X\n"
        "        ^"
    )


def test_every_bad_line_is_reported_and_good_lines_still_parse():
    parsed = parse_program("G1 X\nG0 X1\nG1 (\nG1 Y2\n#=\n", "t.ngc")
    assert [e.spot.line for e in parsed.errors] == [1, 3, 5]
    assert [b.line for b in parsed.blocks] == [2, 4]
    assert all(e.__traceback__ is None for e in parsed.errors)


def test_too_long_line_is_one_clean_error():
    start = time.perf_counter()
    error = error_of("G1 X" + "1" * 10_000_000)
    assert time.perf_counter() - start < 2.0
    assert error.message == f"line is 10000004 characters long; LinuxCNC reads at most {MAX_LINE_CHARS}"
    assert error.spot.col == MAX_LINE_CHARS + 1
    assert len(error.spot.text) == MAX_LINE_CHARS + 1
    assert parse_program("X" + "1" * (MAX_LINE_CHARS - 1), "t.ngc").errors == []


# ------------------------------------------------------------------ expressions


@pytest.mark.parametrize(
    "expression, expected",
    [
        ("[1 + 2 * 3 ** 2]", 19.0),
        ("[2 ** 3 ** 2]", 64.0),  # LinuxCNC: left-associative
        ("[-2 ** 2]", 4.0),  # the sign belongs to the number
        ("[10 - 4 - 3]", 3.0),
        ("[12 / 3 / 2]", 2.0),
        ("[7 MOD 3]", 1.0),
        ("[-7 MOD 3]", 2.0),  # never negative
        ("[1 + 1 EQ 2]", 1.0),
        ("[1 EQ 1.00001]", 1.0),  # absolute tolerance 1e-4
        ("[1 NE 1.001]", 1.0),
        ("[1 LT 2 AND 2 LT 1]", 0.0),
        ("[1 GT 2 OR 2 GE 2]", 1.0),
        ("[1 XOR 1]", 0.0),
        ("[3 LE 3 xor 0]", 1.0),
        ("[ATAN[1]/[-1]]", 135.0),
        ("[ASIN[1]]", 90.0),
        ("[ROUND[2.5] + ROUND[-2.5]]", 0.0),
        ("[ROUND[-2.5]]", -3.0),
        ("[FIX[-1.5]]", -2.0),
        ("[FUP[-1.5]]", -1.0),
        ("[ABS[-3]]", 3.0),
        ("[LN[EXP[2]]]", 2.0),
        ("[SQRT[16]]", 4.0),
        ("-[1]", -1.0),
        ("--1", 1.0),
        ("#1", 2.0),
        ("##3", 2.0),
        ("#[1 + 2]", 1.0),
        ("#<Name>", 5.0),
        ("#99", 0.0),  # an unset numbered parameter reads 0
        ("[EXISTS[#<name>] + EXISTS[#<nope>]]", 1.0),
        ("[EXISTS[#5601]]", 1.0),
        ("[EXISTS[#[#3 - 1]]]", 0.0),  # #0 does not exist
        ("[EXISTS[#99999] + EXISTS[#0] + EXISTS[#-1] + EXISTS[#5602]]", 0.0),  # as LinuxCNC
        ("[EXISTS[##4]]", 0.0),  # #4 = 99999
    ],
)
def test_expression_value(expression: str, expected: float):
    params = {1: 2.0, 3: 1.0, 4: 99999.0, "name": 5.0}
    assert value_of(f"X{expression}", params) == pytest.approx(expected, abs=1e-12)


@pytest.mark.parametrize(
    "func, arg, expected",
    [("SIN", 30, 0.5), ("COS", 60, 0.5), ("TAN", 45, 1.0), ("ACOS", 0.5, 60.0)],
)
def test_angles_are_degrees(func: str, arg: float, expected: float):
    assert value_of(f"X{func}[{arg}]") == pytest.approx(expected, abs=1e-12)


@pytest.mark.parametrize(
    "expression, col, message",
    [
        ("[1 / 0]", 5, "division by zero in '/'"),
        ("[1 MOD 0]", 5, "division by zero in 'MOD'"),
        ("[0 ** -1]", 5, "division by zero in '**'"),
        ("[-8 ** 0.5]", 6, "a negative number cannot be raised to a non-integer power"),
        ("[SQRT[-1]]", 3, "argument to SQRT must not be negative (got -1.0)"),
        ("[LN[0]]", 3, "argument to LN must be positive (got 0.0)"),
        ("[ACOS[2]]", 3, "argument to ACOS must be between -1 and 1 (got 2.0)"),
        ("[ASIN[-1.5]]", 3, "argument to ASIN must be between -1 and 1 (got -1.5)"),
        ("[EXP[1000]]", 3, "EXP[1000.0] is too large"),
        ("[10 ** 400]", 6, "the result of '**' is too large"),
        ("#<nope>", 2, "named parameter #<nope> is not defined"),
        ("##2", 2, "parameter number must be an integer from 1 to 5601"),
        ("#[1.5]", 2, "a parameter number must be an integer"),
        ("#99999", 2, "a parameter number must be an integer from 1 to 5601"),
        ("[EXISTS[##99999]]", 11, "a parameter number must be an integer from 1 to 5601"),
        ("[EXISTS[##5]]", 10, "a parameter number must be an integer (got 1.5)"),
    ],
)
def test_expression_error(expression: str, col: int, message: str):
    line = f"X{expression}"
    parsed = parse_program(line, "t.ngc")
    if parsed.errors:  # a literal that is wrong already when read
        (error,) = parsed.errors
    else:
        with pytest.raises(GcodeSemanticError) as caught:
            value_of(line, {2: 0.0, 5: 1.5})
        error = caught.value
    assert error.message.startswith(message)
    assert error.spot == SourceSpot("t.ngc", 1, col, line)


_OPERANDS = st.integers(1, 99).map(str)
_OPS = st.sampled_from(["+", "-", "*", "/"])


@settings(max_examples=150, deadline=None)
@given(st.lists(st.tuples(_OPS, _OPERANDS), max_size=8), _OPERANDS)
def test_arithmetic_precedence_matches_python(rest, first):
    """For + - * / on positive numbers, LinuxCNC and Python agree on precedence."""
    text = first + "".join(op + n for op, n in rest)
    expected = eval(text)  # noqa: S307 - digits and operators only
    assert value_of(f"X[{text}]") == pytest.approx(expected, rel=1e-12, abs=1e-12)


def _expressions():
    atoms = st.one_of(
        st.floats(0, 1e6, allow_nan=False).map(format_number),
        st.sampled_from(["#1", "#<a>", "##2", "-#1", "[1]"]),
    )

    def extend(inner):
        return st.one_of(
            st.tuples(inner, st.sampled_from(["+", "-", "*", "/", "**", "MOD", "EQ", "LT", "AND"]),
                      inner).map(lambda t: f"[{t[0]} {t[1]} {t[2]}]"),
            st.tuples(st.sampled_from(["SIN", "SQRT", "ABS", "LN", "ROUND", "ACOS"]), inner)
            .map(lambda t: f"{t[0]}[{t[1]}]"),
            st.tuples(inner, inner).map(lambda t: f"ATAN[{t[0]}]/[{t[1]}]"),
            inner.map(lambda e: f"-{e}"),
        )

    return st.recursive(atoms, extend, max_leaves=8)


def _outcome(value: float | Expr, params: dict) -> float | str:
    if not isinstance(value, Expr):
        return value
    try:
        return value.evaluate(params)
    except GcodeSemanticError as e:
        return e.message


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(_expressions())
def test_expression_text_round_trips(expression: str):
    """str(expr) is RS274/NGC that parses back to the same expression."""
    line = f"X{expression}"
    assume(len(line) <= MAX_LINE_CHARS)
    (word,) = one(line).words
    again_line = f"X{word.value}" if isinstance(word.value, Expr) else line
    assume(len(again_line) <= MAX_LINE_CHARS)
    (again,) = one(again_line).words
    assert str(again.value) == str(word.value)
    params = {1: 0.5, 2: 1.0, "a": -3.0}
    assert _outcome(again.value, params) == _outcome(word.value, params)


# ------------------------------------------------------------------ fast path


@pytest.mark.parametrize(
    "line",
    ["X[1]", "X#1", "#1=2", "o100 sub", "%", "X--1", "G1 X1 N5", "G1 X", "G1 (a (b))", "X1.5.3",
     "G1 X1 !", "X" + "1" * MAX_LINE_CHARS],
)
def test_fast_path_leaves_other_lines_to_lark(line: str):
    assert _fast_reader()(line, 1) is None


_LINE_PIECES = st.sampled_from(
    ["G", "x", "Y", "e", "@", "N", "/", " ", "\t", "\r", "1", "0", ".", "-", "+", "(c)", "( a )",
     ";z", "#", "[", "]"])


@settings(max_examples=400, deadline=None)
@given(st.lists(_LINE_PIECES, max_size=16).map("".join))
def test_fast_path_agrees_with_lark_on_generated_lines(line: str):
    block = _fast_reader()(line, 1)
    if block is not None:
        assert repr(block) == repr(parse_line(line, 1, "x"))


def test_fast_path_reads_whole_cam_file():
    path = corpus_root() / TIGER
    if not path.is_file():
        pytest.skip(f"no {path}")
    fast = _fast_reader()
    lines = [t for t in read_program(path).split("\n") if t.strip()]
    assert len(lines) == 67426
    assert all(fast(t, n) is not None for n, t in enumerate(lines, 1))


def test_fast_path_and_lark_give_identical_blocks_on_the_corpus():
    """Every corpus line the fast path accepts gives the same RawBlock through lark.

    repr() compares floats exactly, -0.0 included. Identical lines are compared once:
    a block depends on nothing but its text and line number.
    """
    fast = _fast_reader()
    seen: set[str] = set()
    compared = 0
    for path in corpus_programs():
        for number, text in enumerate(read_program(path).split("\n"), start=1):
            text = text.removesuffix("\r")
            if text in seen or not text.strip(" \t\r"):
                continue
            seen.add(text)
            block = fast(text, number)
            if block is not None:
                assert repr(block) == repr(parse_line(text, number, "x")), (path, number)
                compared += 1
    assert compared > 250_000


# ------------------------------------------------------------------ corpus and robustness


def test_every_corpus_program_parses_without_errors():
    programs = corpus_programs()
    assert len(programs) >= 100
    blocks = 0
    for path in programs:
        parsed = parse_program(read_program(path), path.name)
        if path.parent.name == "bad" and path.name.startswith("exists"):
            continue  # LinuxCNC rejects these EXISTS[] tests (interp/bad)
        assert [str(e) for e in parsed.errors] == [], path
        blocks += len(parsed.blocks)
    assert blocks > 300_000


_MUTATION_BYTES = b"()[]#<>=;%/NnOoXxGgEe@^0123456789.+-* \t\r\x00\xff\xc3"


def _mutate(line: bytes, rng: random.Random) -> bytes:
    b = bytearray(line)
    for _ in range(rng.randint(1, 4)):
        pos = rng.randint(0, len(b))
        byte = rng.choice(_MUTATION_BYTES) if rng.random() < 0.7 else rng.randrange(256)
        op = rng.random()
        if op < 0.4 and b:
            b[min(pos, len(b) - 1)] = byte
        elif op < 0.7:
            b.insert(pos, byte)
        elif b:
            del b[min(pos, len(b) - 1)]
    return bytes(b)


def test_mutated_corpus_lines_give_only_clean_errors():
    rng = random.Random(20240611)
    lines = []
    for path in corpus_programs():
        raw = path.read_bytes().split(b"\n")
        lines += rng.sample(raw, min(30, len(raw)))
    params = {1: 2.0, 2: 0.0, "a": 1.0}
    slowest = 0.0
    for _ in range(20_000):
        mutated = _mutate(rng.choice(lines), rng)
        for encoding in ("utf-8", "latin-1"):
            start = time.perf_counter()
            parsed = parse_program(mutated.decode(encoding, errors="replace"), "m.ngc")
            slowest = max(slowest, time.perf_counter() - start)
            assert all(isinstance(e, GcodeSyntaxError) for e in parsed.errors)
            evaluate_all(parsed.blocks, params)
    assert slowest < 0.5  # no line makes a regex backtrack for long


@settings(max_examples=300, deadline=None)
@given(st.binary(max_size=400))
def test_random_bytes_give_only_clean_errors(data: bytes):
    for encoding in ("utf-8", "latin-1"):
        parsed = parse_program(data.decode(encoding, errors="replace"), "r.ngc")
        assert all(isinstance(e, GcodeSyntaxError) for e in parsed.errors)
        evaluate_all(parsed.blocks, {1: 1.0})


def test_binary_junk_file():
    data = random.Random(7).randbytes(200_000)
    parsed = parse_program(data.decode("utf-8", errors="replace"), "junk.bin")
    assert parsed.errors
    assert all(isinstance(e, GcodeSyntaxError) and e.spot.line > 0 for e in parsed.errors)
