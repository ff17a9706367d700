"""#-parameters: the values a program sets, and rs274ngc's read-only system parameters.

Numbered parameters are one table (a subroutine call saves and restores #1-#30 around it,
gcode/flow.py). Named parameters are global when they start with '_' and otherwise local
to the subroutine (or main program) that set them, as in LinuxCNC.
"""

from __future__ import annotations


class Parameters:
    """What the program set; numbers it did not set read from the interpreter's state.

    gcode/expr.py reads it as a mapping: ``key in params``, ``params[key]`` and
    ``params.get(n, 0.0)``; an unset name is not ``in`` it.
    """

    def __init__(self, interp):
        self._interp = interp
        self.numbered: dict[int, float] = {}
        self.globals: dict[str, float] = {}
        self.locals: dict[str, float] = {}  # the running subroutine's (swapped by calls)

    def __contains__(self, key) -> bool:
        if isinstance(key, str):
            if key[:1] == "_":
                return key in self.globals or predefined(self._interp, key) is not None
            return key in self.locals
        return True

    def __getitem__(self, key) -> float:
        if isinstance(key, str):
            if key[:1] == "_":
                value = self.globals.get(key)
                if value is None:
                    value = predefined(self._interp, key)
                    if value is None:
                        raise KeyError(key)
                return value
            return self.locals[key]
        value = self.numbered.get(key)
        return system_parameter(self._interp, key) if value is None else value

    def get(self, key, default=None):
        try:
            return self[key]
        except KeyError:
            return default

    def __setitem__(self, key, value: float) -> None:
        if isinstance(key, str):
            (self.globals if key[:1] == "_" else self.locals)[key] = value
        else:
            self.numbered[key] = value


def system_parameter(interp, number: int) -> float:
    """rs274ngc's read-only parameters, in program units: 5220 (active system), 5221...
    (work offsets, 5230 ... their rotation), 5210-5213 (G92), 5161/5181 (G28/G30 homes),
    5400-5403 and 5410 (tool number, length offsets, diameter), 5420-5422 (position).
    Any other number reads 0."""
    s = interp.scale
    off = interp.offsets
    if number == 5220:
        return float(off.system + 1)
    if 5221 <= number <= 5400:
        system, index = divmod(number - 5221, 20)
        if index < 3:
            return off.work[system][index] / s
        if index == 9:
            return off.rotation[system]
        return 0.0
    if number == 5210:
        return float(off.axis_set)
    if 5211 <= number <= 5213:
        return off.saved_axis[number - 5211] / s
    if 5161 <= number <= 5163:
        return off.home[280][number - 5161] / s
    if 5181 <= number <= 5183:
        return off.home[300][number - 5181] / s
    if 5420 <= number <= 5422:
        return interp.program_position()[number - 5420]
    if number == 5400:
        return float(interp.tool or 0)
    if 5401 <= number <= 5403:  # the table entry of the tool in the spindle
        tool = interp.tools.get(int(interp.tool or 0))
        return tool.offset[number - 5401] / s if tool else 0.0
    if number == 5410:
        return interp.tool_diameter / s
    return 0.0


def predefined(interp, name: str) -> float | None:
    """LinuxCNC's read-only named parameters (#<_x>, #<_value> ...), None for other names."""
    if name in ("_x", "_y", "_z"):
        return interp.program_position()["xyz".index(name[1])]
    if name in ("_abs_x", "_abs_y", "_abs_z"):
        return interp.pos["xyz".index(name[5])] / interp.scale
    if name in ("_a", "_b", "_c", "_u", "_v", "_w", "_abs_a", "_abs_b", "_abs_c"):
        return 0.0
    value = {
        "_line": lambda: float(interp.line),
        "_value": lambda: interp.flow.return_value,
        "_value_returned": lambda: float(interp.flow.value_returned),
        "_call_level": lambda: float(len(interp.flow.frames) - 1),
        "_current_tool": lambda: float(interp.tool or 0),
        "_selected_tool": lambda: float(interp.selected_tool if interp.selected_tool is not None
                                        else -1),
        "_metric": lambda: float(not interp.inch),
        "_imperial": lambda: float(interp.inch),
        "_absolute": lambda: float(not interp.incremental),
        "_incremental": lambda: float(interp.incremental),
        "_feed": lambda: interp.feed / interp.scale,
        "_rpm": lambda: interp.speed,
        "_plane": lambda: float({"G17": 170, "G18": 180, "G19": 190}[interp.plane]),
        "_motion_mode": lambda: float(interp.motion_mode if interp.motion_mode is not None else -1),
        "_retract_r_plane": lambda: float(interp.retract_to_r),
        "_retract_old_z": lambda: float(not interp.retract_to_r),
        "_task": lambda: 0.0,
        "_remap_level": lambda: 0.0,
    }.get(name)
    return None if value is None else value()
