"""#-parameters: the values a program sets, and rs274ngc's read-only system parameters."""

from __future__ import annotations


class Parameters(dict):
    """What the program set; numbers it did not set read from the interpreter's state.

    gcode/expr.py reads numbered parameters with ``params.get(n, 0.0)``, so ``get`` goes
    through ``__missing__`` too; an unset name stays unset (a KeyError).
    """

    def __init__(self, interp):
        super().__init__()
        self._interp = interp

    def __missing__(self, key):
        if isinstance(key, str):
            raise KeyError(key)
        return system_parameter(self._interp, key)

    def get(self, key, default=None):
        try:
            return self[key]
        except KeyError:
            return default


def system_parameter(interp, number: int) -> float:
    """rs274ngc's read-only parameters, in program units: 5220 (active system), 5221...
    (work offsets), 5211-5213 (G92), 5161/5181 (G28/G30 homes), 5400 (tool), 5420-5422
    (position). Any other number reads 0."""
    s = interp.scale
    off = interp.offsets
    if number == 5220:
        return float(off.system + 1)
    if 5221 <= number <= 5400 and (number - 5221) % 20 < 3:
        return off.work[(number - 5221) // 20][(number - 5221) % 20] / s
    if 5211 <= number <= 5213:
        return off.axis[number - 5211] / s
    if 5161 <= number <= 5163:
        return off.home[280][number - 5161] / s
    if 5181 <= number <= 5183:
        return off.home[300][number - 5181] / s
    if 5420 <= number <= 5422:
        return off.to_program(interp.pos)[number - 5420] / s
    if number == 5400:
        return float(interp.tool or 0)
    return 0.0
