"""O-words, M98/M99, canned cycles, the tool table, G10 and the rules that keep a program
data: subroutine names are names, loops and recursion are bounded, files and programs
named in comments and user M codes are never touched."""

from __future__ import annotations

import os
import random
import sys
from pathlib import Path

import pytest

from gcodetraj.errors import ConfigError, GcodetrajError, ProgramErrors
from gcodetraj.gcode.interpret import interpret
from gcodetraj.gcode.load import load_program
from gcodetraj.gcode.options import GcodeOptions
from gcodetraj.gcode.parse import parse_program
from gcodetraj.gcode.tools import read_tool_table

sys.path.insert(0, str(Path(__file__).parent))  # tests/ is not a package (importlib mode)
from program_gen import (  # noqa: E402
    comp_program,
    cycle_program,
    oword_program,
    polar_program,
    rotated_arc_program,
)


def run(text: str, options=None, name="t.ngc"):
    return interpret(parse_program(text, name), name, options=options)


def ends(text: str, options=None) -> list[list[float]]:
    return [[round(v, 9) for v in s.end.tolist()] for s in run(text, options).segments]


def errors(text: str, options=None):
    with pytest.raises(ProgramErrors) as info:
        run(text, options)
    return info.value.errors


# ---- O-words -------------------------------------------------------------------------------

def test_sub_call_with_arguments_and_locals():
    text = """#1 = 7
o<move> sub
  #<dx> = [#1 * 2]
  G0 X#<dx> Y#2
o<move> endsub
o<move> call [1] [2]
o<move> call [3] [4]
G0 X#1
M2
"""
    assert ends(text) == [[2, 2, 0], [6, 4, 0], [7, 4, 0]]  # #1 restored after the calls


def test_local_named_parameters_are_invisible_to_the_caller():
    (e,) = errors("o1 sub\n#<inner> = 1\no1 endsub\no1 call\nG0 X#<inner>\nM2")
    assert "#<inner> is not defined" in e.message and e.spot.line == 5


def test_return_value_and_subs_after_the_main_program():
    text = "o<f> call [4]\nG0 X#<_value>\nM2\no<f> sub\no<f> return [#1 * 10]\no<f> endsub\n"
    assert ends(text) == [[40, 0, 0]]


def test_if_elseif_else():
    text = """#1 = {v}
o1 if [#1 LT 0]
  G0 X1
o1 elseif [#1 EQ 0]
  G0 X2
o1 else
  G0 X3
o1 endif
M2
"""
    assert [ends(text.format(v=v)) for v in (-1, 0, 1)] == [[[1, 0, 0]], [[2, 0, 0]], [[3, 0, 0]]]


def test_while_do_repeat_break_continue():
    text = """#1 = 0
o1 while [#1 LT 5]
  #1 = [#1 + 1]
  o2 if [#1 EQ 2]
    o1 continue
  o2 endif
  o3 if [#1 EQ 4]
    o1 break
  o3 endif
  G0 X#1
o1 endwhile
o4 repeat [2]
  G0 Y[#<_y> + 1]
o4 endrepeat
#2 = 0
o5 do
  #2 = [#2 + 1]
  G0 Z#2
o5 while [#2 LT 2]
M2
"""
    assert ends(text) == [[1, 0, 0], [3, 0, 0], [3, 1, 0], [3, 2, 0], [3, 2, 1], [3, 2, 2]]


@pytest.mark.parametrize("text, message, line", [
    ("o1 sub\no2 sub\no2 endsub\no1 endsub\nM2", "Nested subroutine definition", 2),
    ("o1 if [1]\nG0 X1\nM2", "'O1 if' has no matching 'O1 endif'", 1),
    ("o1 endwhile\nM2", "'O1 endwhile' without a matching 'O1 while'", 1),
    ("o1 repeat [2]\no1 break\no1 endrepeat\nM2", "'O1 break': no matching while/do label", 2),
    ("o2 endsub\nM2", "Not in subroutine definition", 1),
    ("o9 call\nM2", "Unknown oword number", 1),
    ("o1 sub\nM99\no1 endsub\no1 call\nM2", "'O.... endsub' or 'O.... return' must follow", 2),
    ("M99\nM2", "M99 in the main program repeats it for ever", 1),
])
def test_structure_errors_name_their_line(text, message, line):
    e = errors(text)[0]
    assert e.message.startswith(message) and e.spot.line == line


def test_an_endless_loop_stops_at_the_budget_naming_the_loop():
    text = "G0 X0\no7 while [1]\n  G0 X[#<_x> + 1]\no7 endwhile\nM2\n"
    (e,) = errors(text, GcodeOptions(loop_budget=1000))
    assert e.spot.line == 2 and "does not seem to end" in e.message


def test_recursion_is_limited_to_linuxcnc_levels():
    e = errors("o1 sub\no1 call\no1 endsub\no1 call\nM2")[0]
    assert e.message.startswith("Too many subroutine levels") and e.spot.line == 2
    assert "called from line" in e.message


def test_errors_in_a_subroutine_file_name_that_file_and_the_call(tmp_path):
    (tmp_path / "bad.ngc").write_text("o<bad> sub\nG2 X1\no<bad> endsub\n")
    main = tmp_path / "main.ngc"
    main.write_text("F100\no<bad> call\nM2\n")
    with pytest.raises(ProgramErrors) as info:
        load_program(main)
    (e,) = info.value.errors
    assert (e.spot.file, e.spot.line) == (str(tmp_path / "bad.ngc"), 2)
    assert f"called from {main}:2" in e.message
    assert str(e).startswith(f"{tmp_path / 'bad.ngc'}:2:1: error: R i j k words all missing")


# ---- a program is data ---------------------------------------------------------------------

def test_named_subs_are_found_on_the_path_then_beside_the_program(tmp_path):
    lib, prog = tmp_path / "lib", tmp_path / "prog"
    lib.mkdir()
    prog.mkdir()
    (lib / "hole.ngc").write_text("o<hole> sub\nG0 X#1\no<hole> endsub\n")
    (prog / "hole.ngc").write_text("o<hole> sub\nG0 Y#1\no<hole> endsub\n")
    main = prog / "main.ngc"
    main.write_text("o<hole> call [5]\nM2\n")
    assert [s.end.tolist() for s in load_program(main).segments] == [[0, 5, 0]]
    on_path = GcodeOptions(subroutine_path=(str(lib),))
    assert [s.end.tolist() for s in load_program(main, options=on_path).segments] == [[5, 0, 0]]


@pytest.mark.parametrize("name", ["../../etc/passwd", "/etc/passwd", "a/b", "..", ".hidden"])
def test_a_subroutine_name_is_not_a_path(tmp_path, name):
    main = tmp_path / "main.ngc"
    main.write_text(f"o<{name}> call\nM2\n")
    with pytest.raises(ProgramErrors) as info:
        load_program(main)
    (e,) = info.value.errors
    assert e.spot.line == 1 and "not a path" in e.message


def test_a_symlink_out_of_the_subroutine_folder_is_refused(tmp_path):
    outside, lib = tmp_path / "outside", tmp_path / "lib"
    outside.mkdir()
    lib.mkdir()
    (outside / "secret.ngc").write_text("o<secret> sub\nG0 X1\no<secret> endsub\n")
    os.symlink(outside / "secret.ngc", lib / "secret.ngc")
    main = tmp_path / "main.ngc"
    main.write_text("o<secret> call\nM2\n")
    with pytest.raises(ProgramErrors) as info:
        load_program(main, options=GcodeOptions(subroutine_path=(str(lib),)))
    assert "leads outside" in info.value.errors[0].message


def test_file_writing_comments_and_user_m_codes_are_reported_not_run(tmp_path):
    target = tmp_path / "written.txt"
    text = f"(LOGOPEN,{target})\n(LOG,hello)\n(LOGCLOSE)\nM101 P1 Q2\nG0 X1\nM2\n"
    program = run(text)
    assert not target.exists()
    assert [s.end.tolist() for s in program.segments] == [[1, 0, 0]]
    assert any("(LOGOPEN,...) ignored" in n for n in program.notes)
    assert any("M101 ignored" in n for n in program.notes)


def test_debug_and_print_messages_show_parameter_values():
    program = run("#1 = 2.5\n#<a> = 3\n(DEBUG,one #1 two #<a> none #<b>)\n(PRINT,%d#1)\n(MSG,as is #1)\nM2")
    assert [m[2] for m in program.messages] == ["one 2.500000 two 3.000000 none ######", "2",
                                                "as is #1"]


# ---- M98 / M99 -------------------------------------------------------------------------------

def test_m98_calls_a_fanuc_subprogram_l_times_with_global_parameters():
    text = "#1 = 0\nM98 P10 L3\nG0 Y#1\nM30\nO10\n#1 = [#1 + 1]\nG0 X#1\nM99\n"
    assert ends(text) == [[1, 0, 0], [2, 0, 0], [3, 0, 0], [3, 3, 0]]


def test_m98_needs_its_subprogram():
    (e,) = errors("M98 P5\nM30")
    assert "no 'O5' subprogram" in e.message


# ---- block delete ------------------------------------------------------------------------------

def test_block_delete_lines_run_unless_the_switch_is_on():
    assert ends("G0 X1\n/G0 X2\nM2") == [[1, 0, 0], [2, 0, 0]]
    assert ends("G0 X1\n/G0 X2\nM2", GcodeOptions(block_delete=True)) == [[1, 0, 0]]


# ---- canned cycles -------------------------------------------------------------------------------

def test_g81_g98_g99_retract_levels():
    text = "G0 Z10\nF100\nG98 G81 X1 Y1 Z-2 R1\nG99 X2\nG80\nM2"
    segs = run(text).segments
    assert [(s.kind, [round(v, 9) for v in s.end.tolist()]) for s in segs] == [
        ("rapid", [0, 0, 10]),
        ("rapid", [1, 1, 10]), ("rapid", [1, 1, 1]), ("line", [1, 1, -2]), ("rapid", [1, 1, 10]),
        ("rapid", [2, 1, 10]), ("rapid", [2, 1, 1]), ("line", [2, 1, -2]), ("rapid", [2, 1, 1])]


def test_g83_pecks_back_to_r_and_g73_breaks_chips():
    g83 = run("G0 Z5\nF100\nG83 Z-5 R1 Q2\nM2").segments
    zs = [round(float(s.end[2]), 6) for s in g83]
    assert zs == [5, 1, -1, 1, -0.746, -3, 1, -2.746, -5, 1]  # G99 at start: back to R, as rs274
    g73 = run("G0 Z5\nF100\nG73 Z-3 R1 Q2\nM2").segments
    assert [round(float(s.end[2]), 6) for s in g73] == [5, 1, -1, -0.746, -3, 1]


def test_g82_dwells_and_g84_reverses_the_spindle():
    items = run("G0 Z5\nF100 S500 M3\nG82 Z-1 R1 P0.5\nG84 Z-1 R1 P0.2\nM2").items
    kinds = [(i.kind, getattr(i, "code", None)) for i in items if i.kind in ("dwell", "event")]
    assert ("dwell", None) in kinds
    assert kinds[-5:] == [("event", "M5"), ("event", "M4"), ("dwell", None), ("event", "M5"),
                          ("event", "M3")]


@pytest.mark.parametrize("text, message", [
    ("F1\nG81 X1 Z-1", "R clearance plane unspecified in cycle"),
    ("F1\nG81 X1 R1", "Z value unspecified in xy plane canned cycle"),
    ("F1\nG81 X1 Z2 R1", "R less than z in cycle in xy plane"),
    ("F1\nG91 G81 X1 Z-1 R1 L0", "Cannot do zero repeats of cycle"),
    ("G81 X1 Z-1 R1", "Cannot feed with zero feed rate"),
    ("F1\nG83 X1 Z-1 R1", "Q word missing with g83"),
    ("F1\nG82 X1 Z-1 R1", "Dwell time p word missing with g82"),
    ("F1\nG84 X1 Z-1 R1", "Spindle not turning in G84"),
    ("F1\nG81 X0 Y0 Z-1 R0\nA90", "Cannot put an a in canned cycle"),
])
def test_cycle_errors_are_linuxcncs(text, message):
    assert errors(text)[0].message == message


# ---- tool table, G43, G10 --------------------------------------------------------------------------

def test_tool_table_lengths_apply_with_g43_and_leave_with_g49(tmp_path):
    table = tmp_path / "t.tbl"
    table.write_text("T1 P1 Z10 D6 ;drill\nT2 P2 Z-2.5 D3\n")
    options = GcodeOptions(tool_table=str(table))
    text = "T1 M6\nG43\nG0 Z0\nG43 H2\nG0 Z1\nG49\nG0 Z1\n(DEBUG,#5403 #5410)\nM2"
    program = run(text, options)
    assert [s.end.tolist()[2] for s in program.segments] == [10, -1.5, 1]
    assert program.messages[0][2] == "10.000000 6.000000"


def test_g43_h_without_a_table_says_so():
    program = run("G43 H3\nG0 Z1\nM2")
    assert [s.end.tolist() for s in program.segments] == [[0, 0, 1]]
    assert any("no tool table given" in n for n in program.notes)


def test_g43_h_with_a_tool_the_table_lacks_is_an_error(tmp_path):
    table = tmp_path / "t.tbl"
    table.write_text("T1 P1 Z1\n")
    (e,) = errors("G43 H7\nM2", GcodeOptions(tool_table=str(table)))
    assert "Tool 7 is not in the tool table" in e.message


@pytest.mark.parametrize("text, message, line, col", [
    ("T1 P1 Z1\nT1 P2 Z2\n", "tool T1 is listed twice", 2, 1),
    ("T1 P1 Z1 K3\n", "unknown tool table word 'K'", 1, 10),
    ("P1 Z1\n", "a tool line needs T", 1, 1),
    ("T1 P1 Z=1\n", "expected a tool table word", 1, 7),
])
def test_bad_tool_tables_name_the_line(tmp_path, text, message, line, col):
    table = tmp_path / "t.tbl"
    table.write_text(text)
    with pytest.raises(ConfigError) as info:
        read_tool_table(table)
    e = info.value
    assert e.message.startswith(message) and (e.spot.line, e.spot.col) == (line, col)


def test_g10_l2_rotation_rotates_the_program_about_the_origin():
    assert ends("G10 L2 P1 X10 R90\nG0 X1 Y0\nM2") == [[10, 1, 0]]


def test_g10_l20_and_g52():
    assert ends("G0 X5\nG10 L20 P1 X0\nG0 X1\nG52 X2\nG0 X1\nM2") == [[5, 0, 0], [6, 0, 0],
                                                                      [8, 0, 0]]


def test_g10_l1_and_l10_write_the_table():
    program = run("T1 M6\nG10 L1 P1 Z3\n(DEBUG,#5403)\nG0 Z1\nG10 L10 P1 Z0\n(DEBUG,#5403)\nM2")
    assert [m[2] for m in program.messages] == ["3.000000", "1.000000"]


# ---- fuzzing: random nests, cycles, polar moves and rotated arcs, then mangled -------------------

GENERATORS = (lambda rng: oword_program(rng, depth=4), cycle_program, comp_program, polar_program,
              rotated_arc_program)


@pytest.mark.parametrize("seed", range(150))
def test_random_programs_give_items_or_clean_errors(seed):
    rng = random.Random(seed)
    text = GENERATORS[seed % len(GENERATORS)](rng)
    lines = text.splitlines()
    for _ in range(rng.randint(0, 4)):  # delete, duplicate or swap lines
        i, j = rng.randrange(len(lines)), rng.randrange(len(lines))
        op = rng.choice(("del", "dup", "swap"))
        if op == "del" and len(lines) > 1:
            del lines[i]
        elif op == "dup":
            lines.insert(i, lines[j])
        else:
            lines[i], lines[j] = lines[j], lines[i]
    try:
        run("\n".join(lines) + "\n", GcodeOptions(loop_budget=20000))
    except ProgramErrors as e:
        assert all(isinstance(x, GcodetrajError) and x.spot and x.spot.line > 0 for x in e.errors)


# ---- cutter radius compensation ------------------------------------------------------------------

def _square(comp: str) -> str:
    return (f"F100\nG0 X-10 Y-10\n{comp}\nG1 X0 Y0\nG1 X10\nG1 Y10\nG1 X0\nG1 Y0\nG40\nG1 X-10 Y-10\nM2")


def test_g41_1_and_g42_1_offset_a_square_as_rs274_does():
    """rs274 (LinuxCNC 2.9) gives these ends for the square, D2 (radius 1)."""
    left = run(_square("G41.1 D2")).segments
    assert [(s.kind, [round(v, 4) for v in s.end.tolist()[:2]]) for s in left] == [
        ("rapid", [-10, -10]), ("line", [-0.7071, 0.7071]), ("arc", [0, 1]), ("line", [9, 1]),
        ("line", [9, 9]), ("line", [1, 9]), ("line", [1, 0]), ("line", [-10, -10])]
    right = run(_square("G42.1 D2")).segments  # outside: arcs of radius 1 round the corners
    assert [(s.kind, [round(v, 4) for v in s.end.tolist()[:2]]) for s in right] == [
        ("rapid", [-10, -10]), ("line", [0.4142, -1]), ("line", [10, -1]), ("arc", [11, 0]),
        ("line", [11, 10]), ("arc", [10, 11]), ("line", [0, 11]), ("arc", [-1, 10]),
        ("line", [-1, 0]), ("line", [-10, -10])]


@pytest.mark.parametrize("text, message", [
    ("F100\nG41.1 D2\nG1 X0.5\nM2", "Length of cutter compensation entry move is not greater than "
                                    "the tool radius"),
    ("F100\nG41.1 D2\nG1 X5\nG40\nG2 X6 Y1 R1\nM2", "The move just after exiting cutter "
                                                    "compensation mode must be straight"),
    ("F100\nG41.1 D2\nG42.1 D2\nM2", "Cannot turn cutter radius comp on when already on"),
    ("F100\nG41.1 D2\nG1 X10\nG1 Y10\nG1 X9.5\nG1 Y-5\nM2", "cannot be reached by the tool without gouging"),
    ("F100\nG19 G41.1 D1\nM2", "Cutter radius compensation allowed only in XY, XZ planes"),
    ("F100\nG41.1 D1\nG1 X5\nG81 X1 Z-1 R1\nM2", "Cannot use canned cycles with cutter compensation on"),
])
def test_compensation_errors_are_linuxcncs(text, message):
    assert message in errors(text)[0].message


def test_g41_d_reads_the_tool_table_radius(tmp_path):
    table = tmp_path / "t.tbl"
    table.write_text("T3 P3 Z0 D4\n")
    segs = run("F100\nG41 D3\nG1 X10\nG1 Y10\nG40\nG1 X20\nM2", GcodeOptions(tool_table=str(table))).segments
    # the entry ends 2 to the left of X10, pulled back to X8 by the inside corner after it
    assert [round(v, 9) for v in segs[0].end.tolist()] == [8, 2, 0]


def test_g41_without_a_table_says_so():
    program = run("F100\nG41 D1\nG1 X10\nG40\nM2")
    assert any("compensation radius taken as 0" in n for n in program.notes)


# ---- inverse-time feed -------------------------------------------------------------------------------

def test_g93_f_is_the_inverse_of_the_move_time():
    segs = run("G93 G1 X30 F2\nG1 Y40 F0.5\nG94 G1 X0 F600\nM2").segments
    assert [s.feed for s in segs] == pytest.approx([30 * 2 / 60, 40 * 0.5 / 60, 10.0])


@pytest.mark.parametrize("text, message", [
    ("G93 G1 X1 F2\nG1 X2\nM2", "F word missing with inverse time g1 move"),
    ("G93 G2 X2 R1\nM2", "F word missing with inverse time arc move"),
    ("G93 F1 G81 X1 Z-1 R1\nM2", "Cannot use inverse time feed with canned cycles"),
])
def test_g93_errors(text, message):
    assert errors(text)[0].message == message


# ---- [gcode] in the machine file -------------------------------------------------------------------

def test_machine_file_gcode_paths_are_relative_to_it(tmp_path):
    from gcodetraj.config import load_machine

    (tmp_path / "m").mkdir()
    machine = tmp_path / "m" / "machine.toml"
    machine.write_text('[gcode]\nblock_delete = true\ntool_table = "t.tbl"\nsubroutine_path = ["lib"]\n')
    options = load_machine(str(machine)).gcode_options()
    assert options.block_delete is True
    assert options.tool_table == str(tmp_path / "m" / "t.tbl")
    assert options.subroutine_path == (str(tmp_path / "m" / "lib"),)


def test_machine_file_gcode_typos_are_errors_at_their_line(tmp_path):
    from gcodetraj.config import load_machine

    machine = tmp_path / "machine.toml"
    machine.write_text('[gcode]\nblockdelete = true\n')
    with pytest.raises(ConfigError) as info:
        load_machine(str(machine))
    assert info.value.spot.line == 2
