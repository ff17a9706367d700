"""Coordinate offsets, all in mm, as LinuxCNC composes them:

    machine = rotate(program + axis offset, R of the system) + work offset + tool offset

Work offsets are the nine systems G54..G59.3 set by G10 L2/L20, each with an XY rotation R
(degrees); the axis offset is the one register that G92 and G52 share in LinuxCNC; the tool
offset is the length offset G43/G43.1 apply. ``origin`` is the whole offset while no
rotation is active (the common case, kept as one vector add).
"""

from __future__ import annotations

import math


class Offsets:
    def __init__(self):
        self.work = [[0.0, 0.0, 0.0] for _ in range(9)]
        self.rotation = [0.0] * 9  # degrees, per system
        self.system = 0  # 0 = G54 ... 8 = G59.3
        self.axis = [0.0, 0.0, 0.0]
        self.saved_axis = [0.0, 0.0, 0.0]  # parameters 5211-5213, restored by G92.3
        self.axis_set = False  # parameter 5210: a G92/G52 offset is set (G92.2 keeps it)
        self.tool = [0.0, 0.0, 0.0]
        self.home = {280: [0.0, 0.0, 0.0], 300: [0.0, 0.0, 0.0]}  # G28 / G30, machine mm
        self.origin = (0.0, 0.0, 0.0)
        self.rotated = False
        self._cos, self._sin = 1.0, 0.0

    def _update(self) -> None:
        w, a, t = self.work[self.system], self.axis, self.tool
        angle = self.rotation[self.system]
        self.rotated = angle != 0.0
        self._cos, self._sin = math.cos(math.radians(angle)), math.sin(math.radians(angle))
        self.origin = (w[0] + a[0] + t[0], w[1] + a[1] + t[1], w[2] + a[2] + t[2])

    def to_machine(self, p) -> tuple[float, float, float]:
        if not self.rotated:
            o = self.origin
            return (p[0] + o[0], p[1] + o[1], p[2] + o[2])
        w, a, t, c, s = self.work[self.system], self.axis, self.tool, self._cos, self._sin
        x, y = p[0] + a[0], p[1] + a[1]
        return (c * x - s * y + w[0] + t[0], s * x + c * y + w[1] + t[1], p[2] + a[2] + w[2] + t[2])

    def to_program(self, pos) -> tuple[float, float, float]:
        if not self.rotated:
            o = self.origin
            return (pos[0] - o[0], pos[1] - o[1], pos[2] - o[2])
        w, a, t, c, s = self.work[self.system], self.axis, self.tool, self._cos, self._sin
        x, y = pos[0] - w[0] - t[0], pos[1] - w[1] - t[1]
        return (c * x + s * y - a[0], -s * x + c * y - a[1], pos[2] - w[2] - t[2] - a[2])

    def plane_turn(self, plane: str) -> float:
        """Degrees by which the axes of a G18 or G19 plane are turned about Z (an XY plane
        turned about Z stays the XY plane)."""
        return self.rotation[self.system] if self.rotated and plane != "G17" else 0.0

    def select(self, system: int) -> None:
        self.system = system
        self._update()

    def set_work(self, p: int, values: dict, rotation: float | None = None) -> None:
        """G10 L2: system P (0 = the active one) gets the given offsets (and R)."""
        n = self.system if p == 0 else p - 1
        for axis, v in values.items():
            self.work[n][axis] = v
        if rotation is not None:
            self.rotation[n] = rotation
        self._update()

    def set_work_here(self, p: int, values: dict, pos) -> None:
        """G10 L20: system P gets offsets that make the current point read ``values``
        (machine = rotate(program + axis) + work + tool, solved for work)."""
        n = self.system if p == 0 else p - 1
        saved = self.system
        self.select(n)
        current = self.to_program(pos)
        want = [values.get(i, current[i]) for i in range(3)]
        self.work[n] = [0.0, 0.0, 0.0]
        self._update()
        reached = self.to_machine(want)  # where ``want`` lies with a zero work offset
        self.work[n] = [pos[i] - reached[i] for i in range(3)]
        self.select(saved)

    def set_axis_here(self, values: dict, pos) -> None:
        """G92: the current point reads ``values`` in the active system."""
        program = self.to_program(pos)
        for axis, v in values.items():
            self.axis[axis] += program[axis] - v
        self.saved_axis = list(self.axis)
        self.axis_set = True
        self._update()

    def set_axis(self, values: dict) -> None:
        """G52: a local offset of the given amounts."""
        for axis, v in values.items():
            self.axis[axis] = v
        self.saved_axis = list(self.axis)
        self.axis_set = True
        self._update()

    def clear_axis(self, keep_saved: bool) -> None:
        """G92.1 (forget) or G92.2 (keep for G92.3)."""
        self.axis = [0.0, 0.0, 0.0]
        self.axis_set = False
        if not keep_saved:
            self.saved_axis = [0.0, 0.0, 0.0]
        self._update()

    def restore_axis(self) -> None:
        """G92.3."""
        self.axis = list(self.saved_axis)
        self.axis_set = True
        self._update()

    def set_tool(self, offset) -> None:
        """G43/G43.1/G49: the tool length offset in force."""
        self.tool = list(offset)
        self._update()
