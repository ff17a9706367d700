"""How a program is read: the switches and files LinuxCNC takes from its INI and tool table."""

from __future__ import annotations

from dataclasses import dataclass

from gcodetraj.gcode.flow import LOOP_BLOCK_BUDGET
from gcodetraj.gcode.tools import ToolTable, read_tool_table


@dataclass(frozen=True)
class GcodeOptions:
    """``block_delete``: skip lines starting with '/' (LinuxCNC's block delete switch, off
    when it starts); ``tool_table``: a LinuxCNC tool table file (in mm unless
    ``tool_table_mm_per_unit`` says otherwise); ``subroutine_path``: folders where
    ``o<name> call`` finds name.ngc (before the program's own folder)."""

    block_delete: bool = False
    tool_table: str | None = None
    tool_table_mm_per_unit: float = 1.0
    subroutine_path: tuple[str, ...] = ()
    loop_budget: int = LOOP_BLOCK_BUDGET

    def tools(self) -> ToolTable:
        if self.tool_table is None:
            return ToolTable()
        return read_tool_table(self.tool_table, self.tool_table_mm_per_unit)
