"""Stage 2, blocks -> Program: modal state, units, offsets, arcs, splines, and every error."""

from __future__ import annotations

import importlib.util
import json
import math
from pathlib import Path

import numpy as np
import pytest

from gcodetraj.errors import GcodeSemanticError, GcodetrajError, GcodetrajWarning, ProgramErrors, UnsupportedFeature
from gcodetraj.gcode.interpret import interpret
from gcodetraj.gcode.load import load_program
from gcodetraj.gcode.options import GcodeOptions
from gcodetraj.gcode.parse import parse_program
from gcodetraj.gcode.polar import AT_ORIGIN_G91, TURN_AT_ORIGIN_G91
from gcodetraj.geometry.arc import Arc
from gcodetraj.geometry.base import Dwell, Event, PathMode, Segment, Stop
from gcodetraj.geometry.line import Line
from gcodetraj.geometry.spline import Spline


def run(text: str, start=(0.0, 0.0, 0.0), options=None):
    return interpret(parse_program(text, "t.ngc"), "t.ngc", start, options)


def segments(text: str, start=(0.0, 0.0, 0.0)) -> list[Segment]:
    return run(text, start).segments


def errors(text: str) -> list[GcodetrajError]:
    with pytest.raises(ProgramErrors) as info:
        run(text)
    return info.value.errors


def error(text: str) -> GcodetrajError:
    (e,) = errors(text)
    return e


def ends(text: str, options=None) -> list[list[float]]:
    return [s.end.tolist() for s in run(text, options=options).segments]


# ---- units, distance modes, offsets --------------------------------------------------------

def test_inches_become_mm_and_position_survives_unit_changes():
    assert ends("G20 G0 X1 Y2\nG21 G91 G0 X1\nG20 X1") == [[25.4, 50.8, 0], [26.4, 50.8, 0],
                                                           [51.8, 50.8, 0]]


def test_feed_is_set_before_units_in_a_block():
    """rs274ngc reads F before G20/G21 on the same line, and keeps the physical feed."""
    (a,) = segments("G20 F10 G1 X1")
    assert a.feed == pytest.approx(10 / 60)  # 10 mm/min: F came before G20
    (b,) = segments("G20\nF10\nG1 X1")
    assert b.feed == pytest.approx(254 / 60)
    (c,) = segments("F600\nG20\nG1 X1")
    assert c.feed == pytest.approx(10.0)


def test_rapids_are_infinite_feed_and_zero_moves_are_dropped():
    segs = segments("G0 X1\nG0 X1\nG1 X1 F100\nG1 X2")
    assert [(s.kind, s.feed) for s in segs] == [("rapid", math.inf), ("line", 100 / 60)]


def test_start_position_and_incremental_moves():
    assert ends("G91 G0 X1 Z-1") == [[1, 0, -1]]
    assert [s.end.tolist() for s in segments("G91 G0 X1", start=(1, 2, 3))] == [[2, 2, 3]]
    assert run("M2", start=(1, 2, 3)).start.tolist() == [1, 2, 3]


def test_g92_and_its_variants():
    text = "G0 X10\nG92 X0\nG0 X5\nG92.2\nG0 X5\nG92.3\nG0 X1\nG92.1\nG0 X1"
    assert [e[0] for e in ends(text)] == [10, 15, 5, 11, 1]


def test_work_offsets_g10_and_g53():
    text = "G10 L2 P2 X100 Y-5\nG55 G0 X1 Y1\nG53 G0 X0\nG0 Y0\nG54 X0\nG10 L20 P1 X7\nG0 X8"
    # G53 is for one block (G55 stays); "G54 X0" moves nowhere; after G10 L20 the point reads X7
    assert ends(text) == [[101, -4, 0], [0, -4, 0], [0, -5, 0], [1, -5, 0]]


def test_g52_and_offsets_in_inches():
    assert ends("G20 G52 X1\nG0 X1") == [[50.8, 0, 0]]
    assert ends("G10 L2 P1 X1\nG20 G0 X1") == [[26.4, 0, 0]]


def test_g28_and_g30_go_home():
    segs = segments("G0 X5 Y5 Z5\nG28 G91 Z0\nG90 G28\nG0 X3\nG30.1\nG0 X9\nG30 Y4")
    assert [s.end.tolist() for s in segs] == [[5, 5, 5], [5, 5, 0], [0, 0, 0], [3, 0, 0], [9, 0, 0],
                                             [9, 4, 0], [9, 0, 0]]
    assert {s.kind for s in segs} == {"rapid"}


def test_tool_length_offset_is_zero():
    assert ends("G43 H1 G0 Z1\nG49 G0 Z2") == [[0, 0, 1], [0, 0, 2]]


# ---- arcs ----------------------------------------------------------------------------------

def test_ijk_arc_and_g91_arc():
    (a, b) = segments("F60\nG0 X1 Y1\nG91 G2 X2 Y0 I1 J0")
    assert isinstance(b, Arc) and b.start.tolist() == [1, 1, 0]
    assert b.end.tolist() == [3, 1, 0] and b.center.tolist() == [2, 1, 0]
    assert b.sweep == pytest.approx(-math.pi)


def test_absolute_arc_centres_g90_1():
    (a, b) = segments("F60\nG0 X2 Y2\nG90.1 G3 X0 Y2 I1 J2")
    assert b.center.tolist() == [1, 2, 0] and b.sweep == pytest.approx(math.pi)
    assert "J word missing in absolute center arc" in error("F60\nG90.1 G2 X2 I1").message


def test_absolute_centres_follow_offsets():
    (arc,) = segments("F60\nG92 X-10\nG90.1 G2 X20 I5 J0")  # program X0 is machine 10
    assert arc.center.tolist() == [15, 0, 0] and arc.end.tolist() == [30, 0, 0]


@pytest.mark.parametrize("r, short", [(1.5, True), (-1.5, False)])
def test_r_arcs_negative_r_takes_the_long_way(r, short):
    (arc,) = segments(f"F60\nG2 X2 Y0 R{r}")
    assert (abs(arc.sweep) < math.pi) == short
    assert arc.radius == pytest.approx(1.5)
    assert np.hypot(*(arc.center[:2] - [1, 0])) == pytest.approx(math.sqrt(1.5**2 - 1))
    assert (arc.center[1] < 0) == short  # clockwise over the top: centre below the chord


def test_r_semicircle_and_r_errors():
    (arc,) = segments("F60\nG3 X2 R1")
    assert arc.center.tolist() == pytest.approx([1, 0, 0]) and arc.sweep == pytest.approx(math.pi)
    assert error("F60\nG2 X3 R1").message == "Arc radius too small to reach end point"
    assert error("F60\nG0 X1\nG2 X1 R1").message == "Current point same as end point of arc"
    assert error("F60\nG2 Z1 R1").message == "X and y words missing for arc in xy plane"


def test_full_circles_and_turns():
    (full,) = segments("F60\nG0 X1\nG2 I-1")[1:]
    assert full.sweep == -2 * math.pi and full.end.tolist() == [1, 0, 0]
    (turns,) = segments("F60\nG0 X1\nG3 X0 Y1 I-1 P3")[1:]
    assert turns.sweep == pytest.approx(2 * 2 * math.pi + math.pi / 2)
    assert error("F60\nG2 X1 I1 P0").message == "P value should be 1 or greater with G2 or G3"
    assert error("F60\nG2 X1 I1 P1.5").message == "P value not an integer with M19 G2 or G3"


@pytest.mark.parametrize("plane, text, center, normal", [
    ("G17", "G17 G3 X-1 Y0 Z2 I-1 J0", [0, 0, 0], [0, 0, 1]),
    ("G18", "G18 G3 X-1 Z0 Y2 I-1 K0", [0, 0, 0], [0, 1, 0]),
    ("G19", "G19 G3 Y-1 Z0 X2 J-1 K0", [0, 0, 0], [1, 0, 0]),
])
def test_helices_in_each_plane(plane, text, center, normal):
    start = {"G17": "X1", "G18": "X1", "G19": "Y1"}[plane]
    (arc,) = segments(f"F60\nG0 {start}\n{text}")[1:]
    assert arc.plane == plane and arc.center.tolist() == center
    assert arc.to_json()["normal"] == normal
    assert arc.sweep == pytest.approx(math.pi) and arc.h == 2.0


def test_g18_g2_turns_clockwise_seen_from_plus_y():
    """Counter-clockwise about +Y takes Z toward X, so G2 from X1 leaves toward +Z and needs
    three quarters of a turn to reach Z-1."""
    (arc,) = segments("F60\nG0 X1\nG18 G2 X0 Z-1 I-1 K0")[1:]
    assert arc.sweep == pytest.approx(-1.5 * math.pi)
    mid = arc.at([0.5])[0]
    tangent = arc.at([0.0], 1)[0]
    assert tangent[2] > 0  # leaves X1 towards +Z
    assert np.cross([1, 0, 0], tangent)[1] < 0  # clockwise about +Y
    assert math.hypot(mid[0], mid[2]) == pytest.approx(1)


def test_arc_errors_follow_linuxcnc():
    assert error("F60\nG2 X1").message == "R i j k words all missing for arc"
    assert error("F60\nG2 X1 R1 I1").message == "Mixed radius ijk format for arc"
    assert error("G2 X1 I1").message == "Cannot make arc with zero feed rate"
    assert error("F60\nG2 X1 I1 K1").message == "K word given for arc in xy plane"
    assert error("F60\nG18 G2 X1 J1").message == "J word given for arc in xz plane"
    assert error("F60\nG19 G2 Y1 I1").message == "I word given for arc in yz plane"
    assert error("F60\nG2 X0.5 I0.00001").message.startswith(
        "Zero-radius arc: start=(X0.0000,Y0.0000)")


def test_spiral_within_tolerance_meets_the_programmed_end():
    (arc,) = segments("F60\nG2 X50 I25.01")  # r1 = 25.01, r2 = 24.99: within 0.028 mm
    assert arc.end.tolist() == [50, 0, 0] and np.allclose(arc.at([1.0])[0], [50, 0, 0])
    assert arc.dr == pytest.approx(-0.02)


# ---- polar coordinates (@ distance, ^ angle) ------------------------------------------------

def test_polar_words_in_g90_are_about_the_origin_of_the_system():
    got = ends("G10 L2 P1 X10 Y0\nG0 @2 ^90\nG0 @4\nG0 ^180\nG20 G0 @1 ^0")
    assert np.allclose(got, [[10, 2, 0], [10, 4, 0], [6, 0, 0], [35.4, 0, 0]])


def test_polar_words_in_g91_stretch_then_turn_the_current_vector():
    got = ends("G0 X3 Y0\nG91 G0 @1\nG0 ^90\nG0 @-2 ^90 Z1")
    assert np.allclose(got, [[3, 0, 0], [4, 0, 0], [0, 4, 0], [-2, 0, 1]])


def test_repeated_polar_words_count_with_the_last_value():
    assert np.allclose(ends("G0 @1 @2 ^0 ^90"), [[0, 2, 0]])


def test_polar_arc_end_and_g91_cycle_repeats():
    arc = segments("G0 X2 F1\nG3 ^90 R2")[1]
    assert np.allclose(arc.end, [0, 2, 0]) and np.allclose(arc.center, [0, 0, 0])
    holes = [s.end for s in segments("G0 X2 Z1 F1\nG91 G99 G81 ^90 R-0.5 Z-1 L3") if s.kind == "line"]
    assert np.allclose(holes, [[0, 2, -0.5], [-2, 0, -0.5], [0, -2, -0.5]])


def test_a_g18_arc_in_a_rotated_system_turns_with_its_plane():
    """R90 turns program X onto machine Y: the XZ arc lies in the machine's YZ plane."""
    (arc,) = [s for s in segments("G10 L2 P1 X5 R90\nG0 X1 Y0 Z0\nG18 G2 X0 Z1 I-1 K0 F1")
              if s.kind == "arc"]
    h = math.sqrt(0.5)
    assert np.allclose(arc.at([0.0, 0.5, 1.0]), [[5, 1, 0], [5, h, h], [5, 0, 1]])
    assert np.allclose(arc.center, [5, 0, 0]) and np.allclose(arc.normal, [-1, 0, 0])


# ---- splines -------------------------------------------------------------------------------

def test_g5_cubic_and_its_series_tangent():
    a, b = segments("F60\nG5 I1 J0 P-1 Q0 X3 Y1\nG5 P0 Q-1 X5 Y5")
    assert isinstance(a, Spline) and a.degree == 3
    assert a.control_points.tolist() == [[0, 0, 0], [1, 0, 0], [2, 1, 0], [3, 1, 0]]
    assert b.control_points[1].tolist() == [4, 1, 0]  # previous end tangent: -(P, Q)
    assert error("F60\nG5 P1 Q1 X1 Y1").message == \
        "Must specify both I and J on the first G5 of a series"
    assert error("F60\nG5 I1 X1 Y1 P1 Q1").message == "Must specify both I and J, or neither"
    assert error("F60\nG5 I1 J1 X1 Y1").message == "Must specify both P and Q with G5"
    assert error("F60\nG18 G5 I1 J1 P1 Q1 X1").message == "Splines must be in the XY plane"


def test_g5_1_quadratic():
    (q,) = segments("F60\nG20 G5.1 X2 Y0 I1 J1")
    assert q.degree == 2 and q.control_points.tolist() == [[0, 0, 0], [25.4, 25.4, 0], [50.8, 0, 0]]
    assert segments("F60\nG5.1 I0 J0 X0 Y0") == []  # every control point at the start
    assert error("F60\nG5.1 X2 I1").message == "Must specify both I and J with G5.1"
    assert error("F60\nG5.1 X2 Z1 I1 J1").message == "Splines may not have motion in Z, A, B, or C"


def test_g5_2_nurbs_block():
    (n,) = segments("F60\nG5.2 X1 Y1 P2 L4\nX2 Y-1 P1\nX3 Y0 P1\nG5.3\nG0 X0")[:1]
    assert n.degree == 3
    assert n.control_points.tolist() == [[0, 0, 0], [1, 1, 0], [2, -1, 0], [3, 0, 0]]
    assert n.weights.tolist() == [1, 2, 1, 1]
    assert n.knots.tolist() == [0, 0, 0, 0, 1, 1, 1, 1]
    (m,) = segments("F60\nG5.2 P3 L3\nX1 Y1 P1\nX2 Y0 P1\nX3 Y1 P1\nG5.3")
    assert m.weights.tolist() == [3, 1, 1, 1] and m.knots.tolist() == [0, 0, 0, 0.5, 1, 1, 1]


def test_g5_2_in_the_zx_plane():
    (n,) = segments("F60\nG18 G5.2 P1 L3\nZ0 X1 P1\nZ2 X2 P1\nZ2 X0 P1\nZ0 X0 P2\nG5.3")
    assert n.control_points.tolist() == [[0, 0, 0], [1, 0, 0], [2, 0, 2], [0, 0, 2], [0, 0, 0]]


def test_g5_2_errors():
    assert error("F60\nG5.3").message == "Cannot use G5.3 without G5.2 first"
    assert error("F60\nG5.2 X1 Y1 P1 L4\nX2 Y2 P1\nG5.3").message == \
        "You must specify a number of control points at least equal to the order L = 4"
    assert error("F60\nG5.2 X1 P1").message == \
        "You must specify both X and Y coordinates for Control Points"
    assert error("F60\nG5.2 X1 Y1\nG5.3").message == \
        "Must specify positive weight P for every Control Point"
    assert error("G5.2 X1 Y1 P1").message == "Cannot make a NURBS with 0 feedrate"
    e = errors("F60\nG5.2 X1 Y1 P1\nX2 Y0 P1\nG1 X5")
    assert e[0].message == "G5.2 NURBS block not closed by G5.3 before other motion"


# ---- modal groups and block legality -------------------------------------------------------

@pytest.mark.parametrize("text, message, line, col", [
    ("G1 X1", "Cannot do g1 with zero feed rate", 1, 1),
    ("F1\nG0 G1 X1", "Two g codes used from same modal group", 2, 4),
    ("M3 M4", "Two m codes used from same modal group", 1, 4),
    ("G0 X1 X2", "Multiple x words on one line", 1, 7),
    ("X1", "Cannot use axis values without a g code that uses them", 1, 1),
    ("G80 X1", "Cannot use axis values with g80", 1, 1),
    ("G92", "All axes missing with g52 or g92", 1, 1),
    ("G4", "Dwell time missing with g4", 1, 1),
    ("G4 P-1", "Negative p word used", 1, 4),
    ("G0 X1 P1", "P word with no G2 G3 G4 G10 G64 G5 G5.2 G76 G82 G86 G88 G89 or M50 M51 M52 M53 "
                 "M62 M63 M64 M65 M66 or user M code to use it", 1, 7),
    ("G61 R0.5", "R word with no g code that uses it", 1, 5),
    ("G0 X1 I1", "I word with no G2, G3, G5, G5.1, G10, G76, or G87 to use it", 1, 7),
    ("G0 X1 H1", "H word with no G43 or G76 to use it", 1, 7),
    ("G0 X1 L2", "L word with no G10, cutter compensation, canned cycle, digital/analog input, or "
                 "NURBS code", 1, 7),
    ("G10 L3 P1 X0", "Line with G10 does not have L1, L10, L11, L2, or L20", 1, 1),
    ("G10 L2 P10 X0", "P value out of range (0-9) with G10 L2", 1, 8),
    ("G2.5 X1", "Unknown g code used: G2.5", 1, 1),
    ("M200", "M code greater than 199: M200", 1, 1),
    ("M47", "Unknown m code used: M47", 1, 1),
    ("F-1", "Negative f word used", 1, 1),
    ("G53 G91 G0 X1", "Cannot use g53 incremental", 1, 1),
    ("G53 G2 X1 I1 F1", "Must use g0 or g1 with g53", 1, 1),
    ("G0 G92 X2", "Cannot use two g codes that both use axis values", 1, 1),
    # polar coordinates (the G17-only rule uses the plane in force before the block)
    ("G18\nG1 @1 ^30 F1", "Cannot use polar coordinate except in G17 plane", 2, 4),
    ("G18\nG17 G1 @1 F1", "Cannot use polar coordinate except in G17 plane", 2, 8),
    ("G0 X1 Z1 F1\nG18 G81 @1 R1 Z0", "Cannot use polar coordinate except in G17 plane", 2, 9),
    ("G0 X1 F1\nG18 G2 @2 R1", "X and z words missing for arc in xz plane", 2, 5),
    ("G1 X1 @1 ^30 F1", "Cannot specify both polar coordinate and X word", 1, 4),
    ("G1 ^30 Y1 F1", "Cannot specify both polar coordinate and Y word", 1, 8),
    ("G1 @2 F1", "Must specify angle in polar coordinate if at the origin", 1, 4),
    ("G91 G1 @1 F1", AT_ORIGIN_G91, 1, 8),
    ("G91 G1 ^10 F1", TURN_AT_ORIGIN_G91, 1, 8),
    ("G0 X1\nG91 G1 @-1 ^10 F1", TURN_AT_ORIGIN_G91, 2, 8),
    ("G92 @1", "Polar coordinates can only be used for motion", 1, 1),
    ("G10 L2 P1 @1", "Polar coordinates can only be used for motion", 1, 11),
    ("G52 @1", "All axes missing with g52 or g92", 1, 1),
    ("G28 @1", "Polar coordinates can only be used for motion", 1, 5),
    ("G53 G0 @1 ^3", "Cannot use polar coordinates with G53", 1, 8),
    ("@1", "Cannot use axis values without a g code that uses them", 1, 1),
    ("G80 @1", "Cannot use axis values with g80", 1, 1),
    ("G0 X1 F1\nG91 G81 R1 Z-1 ^10\nG80 G90 G0 X0 Y0\nG91 G81 R1 Z-1 ^10", AT_ORIGIN_G91, 4, 5),
])
def test_block_errors_have_linuxcnc_text_and_position(text, message, line, col):
    e = error(text)
    assert isinstance(e, GcodeSemanticError)
    assert (e.message, e.spot.file, e.spot.line, e.spot.col) == (message, "t.ngc", line, col)
    assert str(e).startswith(f"t.ngc:{line}:{col}: error: {message}")


def test_g80_next_to_another_motion_is_ignored():
    assert ends("G80 G0 X1") == [[1, 0, 0]]


@pytest.mark.parametrize("text, feature, col", [
    ("G95", "feed per revolution (G95)", 1),
    ("G38.2 Z-1 F1", "probing (G38.2)", 1),
    ("G33 Z-1 K1", "spindle-synchronised motion (G33)", 1),
    ("G0 X1 A5", "rotary/extra axis words (A)", 7),
    ("F1\nG5 @1 ^30 I1 J0 P1 Q1", "polar coordinates with G5 splines", 4),
    ("M66 P1", "digital/analog I/O (M66)", 1),
    ("G7", "lathe diameter mode (G7)", 1),
    ("G76 P0.05 Z-1 I-0.07 J0.01 K0.04", "threading cycle (G76)", 1),
    ("G33.1 Z-1 K1", "rigid tapping (G33.1)", 1),
    ("G88 X1 Y1 Z-1 R1 P1", "boring with a manual retract, which a setpoint table cannot hold "
                            "(G88)", 1),
    ("F1\nG5.2 X1 Y1 Z1 P1", "out-of-plane motion in a G5.2 NURBS block (Z)", 12),
])
def test_unsupported_features_are_named(text, feature, col):
    e = errors(text)[0]
    assert isinstance(e, UnsupportedFeature)
    assert e.message == f"unsupported feature: {feature}"
    assert e.spot.line == text.count("\n") + 1 and e.spot.col == col


def test_modal_continuation_of_an_unsupported_cycle_is_unsupported_too():
    e = errors("G88 X1 Y1 Z-1 R1 P1\nX2\nX3")
    assert [(x.spot.line, type(x)) for x in e] == [(i, UnsupportedFeature) for i in (1, 2, 3)]


def test_extra_axis_offsets_are_accepted():
    assert ends("G10 L2 P1 X0 Y0 Z0 A0 B0 C0\nG92 X0 A0\nG0 X1") == [[1, 0, 0]]


def test_errors_are_all_reported_and_do_not_cascade():
    e = errors("G20 G1 X1\nG1 X2 F10\nG2 X3\nG1 Y1 X2 X3\nG0 Y5\nG1 Q1 Y1")
    assert [(x.spot.line, x.message) for x in e] == [
        (1, "Cannot do g1 with zero feed rate"), (3, "R i j k words all missing for arc"),
        (4, "Multiple x words on one line"),
        (6, "Q word with no G5, G10, G64, G73, G76, G83, M19, M66, M67, M68 or user M code "
            "that uses it")]


# ---- order of execution, parameters, non-motion items --------------------------------------

def test_items_come_in_rs274ngc_order():
    items = run("T3 M6\nS1000 M3 G4 P2 G1 X1 F60 M0\nM8\nM9\nM30\nG1 X5").items
    assert [type(i) for i in items] == [Event, Event, Event, Event, Dwell, Line, Stop, Event,
                                        Event, Stop]
    assert [getattr(i, "code", None) for i in items] == ["T", "M6", "S", "M3", None, None, "M0",
                                                         "M8", "M9", "M30"]
    assert items[1].value == 3 and items[2].value == 1000 and items[4].seconds == 2
    assert items[-1].code == "M30"  # nothing after the program end is read


def test_assignments_take_effect_after_the_line():
    assert ends("#1=1\n#1=2 G0 X#1\nG0 Y#1") == [[1, 0, 0], [1, 2, 0]]
    assert ends("#<depth>=-3\nG0 Z[#<depth>+1]") == [[0, 0, -2]]
    assert "#<depth>" in error("G0 Z#<depth>").message


def test_system_parameters_read_the_state():
    assert ends("G10 L2 P1 X4\nG0 X1\nG0 Y#5221\nG0 Z#5420") == [[5, 0, 0], [5, 4, 0], [5, 4, 1]]


def test_path_control_modes():
    segs = segments("F60\nG61 G1 X1\nG61.1 X2\nG64 X3\nG20 G64 P0.01 X4\nG64 P0.01 Q0.02 X5")
    modes = [(s.control.mode, s.control.p, s.control.q) for s in segs]
    assert modes[:3] == [(PathMode.EXACT_PATH, None, None), (PathMode.EXACT_STOP, None, None),
                         (PathMode.BLEND, None, None)]
    assert modes[3] == (PathMode.BLEND, pytest.approx(0.254), pytest.approx(0.254))
    assert modes[4] == (PathMode.BLEND, pytest.approx(0.254), pytest.approx(0.508))


def test_percent_block_delete_and_program_end():
    assert ends("%\nG0 X1\n/G0 X9\n%\nG0 X2") == [[1, 0, 0], [9, 0, 0]]  # block delete off
    assert ends("%\nG0 X1\n/G0 X9\n%\nG0 X2", GcodeOptions(block_delete=True)) == [[1, 0, 0]]
    assert ends("G0 X1\n%\nG0 X2") == [[1, 0, 0], [2, 0, 0]]  # '%' only ends a '%' program
    assert ends("G0 X1\nM2\nG1 X2") == [[1, 0, 0]]


def test_g96_g97_are_spindle_events():
    items = run("G96 D2500 S200 M3\nG97 S1000").items
    assert [(i.code, i.value) for i in items] == [("G96", 200), ("S", 200), ("M3", None),
                                                 ("G97", 1000), ("S", 1000)]


# ---- loading files -------------------------------------------------------------------------

def test_load_program_rejects_unreadable_input_cleanly(tmp_path):
    cases = {"dir": None, "binary.ngc": b"G0 X1\n\x00\x01\x02", "latin1.ngc": b"G0 X1 (caf\xe9)\n"}
    for name, data in cases.items():
        path = tmp_path / name
        if data is None:
            path.mkdir()
        else:
            path.write_bytes(data)
    with pytest.raises(GcodetrajError, match="is a directory") as a:
        load_program(tmp_path / "dir")
    with pytest.raises(GcodetrajError, match="no such file"):
        load_program(tmp_path / "missing.ngc")
    with pytest.raises(GcodetrajError, match="NUL byte") as b:
        load_program(tmp_path / "binary.ngc")
    with pytest.warns(GcodetrajWarning, match=r"not UTF-8 \(byte 0xe9\): read as Windows-1252") as c:
        load_program(tmp_path / "latin1.ngc")  # a Windows CAM's comment: read, with a warning
    assert str(a.value).startswith(str(tmp_path / "dir"))
    spot = c[0].message.spot
    assert (b.value.spot.line, spot.line, spot.col) == (2, 1, 11)


def test_load_program_reports_syntax_and_semantic_errors_together(tmp_path):
    path = tmp_path / "p.ngc"
    path.write_text("G0 X1\nG1 X[1+\nG1 X2\nG0 Y#<nope>\n", encoding="utf-8")
    with pytest.raises(ProgramErrors) as info:
        load_program(path)
    assert [(e.spot.line, type(e).__name__) for e in info.value.errors] == [
        (2, "GcodeSyntaxError"), (3, "GcodeSemanticError"), (4, "GcodeSemanticError")]
    assert all(e.spot.file == str(path) for e in info.value.errors)
    program = load_program(_write(tmp_path, "ok.ngc", "\ufeffG21\r\nG0 X1\r\n"))
    assert program.file == str(tmp_path / "ok.ngc") and len(program.segments) == 1


def _write(folder: Path, name: str, text: str) -> Path:
    path = folder / name
    path.write_bytes(text.encode("utf-8"))
    return path


# ---- golden fixtures (tests/fixtures/interpret, regenerated by tests/regen_fixtures.py) -----

def _regen():
    path = Path(__file__).with_name("regen_fixtures.py")
    spec = importlib.util.spec_from_file_location("regen_fixtures", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


REGEN = _regen()
FIXTURES = REGEN.inputs("interpret")


def _close(a, b) -> bool:
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(_close(a[k], b[k]) for k in a)
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(_close(x, y) for x, y in zip(a, b))
    if isinstance(a, float) or isinstance(b, float):
        return math.isclose(a, b, rel_tol=1e-12, abs_tol=1e-9)
    return a == b


def test_fixtures_exist():
    assert len(FIXTURES) >= 4


@pytest.mark.parametrize("source", FIXTURES, ids=lambda p: p.stem)
def test_interpret_fixture(source):
    """Numbers within 1e-9 mm (1e-12 relative); everything else exactly."""
    expected = json.loads(REGEN.expected_path(source).read_text(encoding="utf-8"))
    got = json.loads(REGEN.dump(REGEN.STAGES["interpret"](source)))
    assert _close(got, expected), REGEN.dump(REGEN.STAGES["interpret"](source))


def test_a_cycle_without_g98_or_g99_retracts_to_r():
    """rs274ngc starts in G99 (rs274 2.9 prints the retract to R=1, not back to Z5)."""
    retracts = [s.end[2] for s in segments("G0 Z5\nG81 X1 Y1 Z-1 R1 F100\nX2") if s.kind == "rapid"]
    assert retracts[-1] == 1.0 and 5.0 not in retracts[2:]
    with_g98 = [s.end[2] for s in segments("G0 Z5\nG98 G81 X1 Y1 Z-1 R1 F100\nX2") if s.kind == "rapid"]
    assert with_g98[-1] == 5.0
