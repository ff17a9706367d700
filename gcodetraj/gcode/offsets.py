"""Coordinate offsets, all in mm: machine = program + work offset + axis offset.

Work offsets are the nine systems G54..G59.3 set by G10 L2/L20; the axis offset is the one
register that G92 and G52 share in LinuxCNC. Tool length offsets are zero (no tool table).
"""

from __future__ import annotations


class Offsets:
    def __init__(self):
        self.work = [[0.0, 0.0, 0.0] for _ in range(9)]
        self.system = 0  # 0 = G54 ... 8 = G59.3
        self.axis = [0.0, 0.0, 0.0]
        self.saved_axis = [0.0, 0.0, 0.0]  # parameters 5211-5213, restored by G92.3
        self.home = {280: [0.0, 0.0, 0.0], 300: [0.0, 0.0, 0.0]}  # G28 / G30, machine mm
        self.origin = (0.0, 0.0, 0.0)

    def _update(self) -> None:
        w = self.work[self.system]
        self.origin = (w[0] + self.axis[0], w[1] + self.axis[1], w[2] + self.axis[2])

    def to_program(self, pos) -> tuple[float, float, float]:
        o = self.origin
        return (pos[0] - o[0], pos[1] - o[1], pos[2] - o[2])

    def select(self, system: int) -> None:
        self.system = system
        self._update()

    def set_work(self, p: int, values: dict) -> None:
        """G10 L2: system P (0 = the active one) gets the given offsets."""
        work = self.work[self.system if p == 0 else p - 1]
        for axis, v in values.items():
            work[axis] = v
        self._update()

    def set_work_here(self, p: int, values: dict, pos) -> None:
        """G10 L20: system P gets offsets that make the current point read ``values``."""
        work = self.work[self.system if p == 0 else p - 1]
        for axis, v in values.items():
            work[axis] = pos[axis] - self.axis[axis] - v
        self._update()

    def set_axis_here(self, values: dict, pos) -> None:
        """G92: the current point reads ``values`` in the active system."""
        w = self.work[self.system]
        for axis, v in values.items():
            self.axis[axis] = pos[axis] - w[axis] - v
        self.saved_axis = list(self.axis)
        self._update()

    def set_axis(self, values: dict) -> None:
        """G52: a local offset of the given amounts."""
        for axis, v in values.items():
            self.axis[axis] = v
        self.saved_axis = list(self.axis)
        self._update()

    def clear_axis(self, keep_saved: bool) -> None:
        """G92.1 (forget) or G92.2 (keep for G92.3)."""
        self.axis = [0.0, 0.0, 0.0]
        if not keep_saved:
            self.saved_axis = [0.0, 0.0, 0.0]
        self._update()

    def restore_axis(self) -> None:
        """G92.3."""
        self.axis = list(self.saved_axis)
        self._update()
