"""Named G and M codes and modal groups, as rs274ngc names them (interp_internal.hh).

G codes are integers ten times their number (G5.2 -> G_5_2 = 52, G59.3 -> G_59_3 = 593), so
that they compare exactly; M codes are their number.
"""

from __future__ import annotations

# ---- G codes
G_0, G_1, G_2, G_3, G_4 = 0, 10, 20, 30, 40
G_5, G_5_1, G_5_2, G_5_3 = 50, 51, 52, 53
G_10 = 100
G_17, G_18, G_19 = 170, 180, 190
G_20, G_21 = 200, 210
G_28, G_28_1, G_30, G_30_1 = 280, 281, 300, 301
G_33, G_33_1, G_76 = 330, 331, 760
G_40, G_41, G_41_1, G_42, G_42_1 = 400, 410, 411, 420, 421
G_43, G_43_1, G_43_2, G_49 = 430, 431, 432, 490
G_52, G_53 = 520, 530
G_54, G_55, G_56, G_57, G_58, G_59, G_59_1, G_59_2, G_59_3 = (
    540, 550, 560, 570, 580, 590, 591, 592, 593)
G_61, G_61_1, G_64 = 610, 611, 640
G_73, G_74 = 730, 740
G_80, G_81, G_82, G_83, G_84, G_85, G_86, G_87, G_88, G_89 = (
    800, 810, 820, 830, 840, 850, 860, 870, 880, 890)
G_90, G_91, G_90_1, G_91_1 = 900, 910, 901, 911
G_92, G_92_1, G_92_2, G_92_3 = 920, 921, 922, 923
G_93, G_94, G_95 = 930, 940, 950
G_96, G_97 = 960, 970
G_98, G_99 = 980, 990

CANNED_CYCLES = frozenset((G_73, G_74, G_81, G_82, G_83, G_84, G_85, G_86, G_87, G_88, G_89))
CUTTER_COMP = frozenset((G_41, G_41_1, G_42, G_42_1))

# ---- modal groups (rs274ngc's block->g_modes / m_modes indices)
GROUP_NON_MODAL = 0  # G4, G10, G28, G30, G52, G53, G92 ...
GROUP_MOTION = 1
GROUP_PLANE = 2
GROUP_DISTANCE = 3
GROUP_ARC_DISTANCE = 4
GROUP_FEED_MODE = 5
GROUP_UNITS = 6
GROUP_CUTTER_COMP = 7
GROUP_TOOL_LENGTH = 8
GROUP_RETRACT = 10
GROUP_COORD_SYSTEM = 12
GROUP_PATH_CONTROL = 13
GROUP_SPINDLE_MODE = 14
GROUP_LATHE = 15

M_GROUP_STOP = 4  # M0 M1 M2 M30 M60, M98 M99
M_GROUP_TOOL = 6  # M6, M61
M_GROUP_SPINDLE = 7  # M3 M4 M5 M19
M_GROUP_COOLANT = 8  # M7 M8 M9
M_GROUP_OVERRIDE = 9  # M48 .. M53
M_GROUP_USER = 10  # M70 .. M73, M100 .. M199

# ---- M codes
M_0, M_1, M_2, M_30, M_60 = 0, 1, 2, 30, 60
M_3, M_4, M_5 = 3, 4, 5
M_6 = 6
M_98, M_99 = 98, 99
USER_M_CODES = range(100, 200)


def g_name(code: int) -> str:
    return f"G{code // 10}" if code % 10 == 0 else f"G{code // 10}.{code % 10}"
