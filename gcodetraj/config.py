"""Machine limits and planner options, validated by pydantic.

A machine file is TOML with a ``[limits]`` and a ``[planner]`` table (see samples/machine.toml),
and for `gcodetraj simulate` a ``[drive]`` table (gcodetraj/simulate/params.py).
Command-line flags override it. Every message names the quantity, the axis, the value and the
accepted range.
"""

from __future__ import annotations

import difflib
import math
import tomllib
import typing
from pathlib import Path

import numpy as np
from pydantic import BaseModel, ConfigDict, ValidationError, field_validator

from gcodetraj.errors import ConfigError, SourceSpot, UsageError
from gcodetraj.geometry.base import PathMode, Segment
from gcodetraj.limits import Limits
from gcodetraj.simulate.params import DriveSection

AXES = ("x", "y", "z")

# Accepted ranges: (low, high) in the quantity's unit; low is exclusive.
RANGES = {
    "vmax": (0.0, 1e5, "mm/s"),
    "amax": (0.0, 1e7, "mm/s^2"),
    "jmax": (0.0, 1e10, "mm/s^3"),
}
EXAMPLES = {"vmax": (80, 40), "amax": (500, 250), "jmax": (10000, 5000)}  # for messages: all axes, z alone
PERIOD_RANGE = (1e-5, 0.1)  # s: 10 us .. 100 ms
# Below this the solver's feasibility tolerance and float rounding of mm coordinates swamp it.
MIN_TOLERANCE = 1e-6  # mm
MAX_TOLERANCE = 100.0  # mm
EXACT_SPANS_RANGE = (4, 400)  # knot spans N of alpha per smooth piece in exact mode


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _axis_triple(name: str, value) -> tuple[float, float, float]:
    low, high, unit = RANGES[name]
    if _is_number(value):
        value = [value] * 3
    # A quoted number is a string, not a list of its characters.
    if not isinstance(value, (list, tuple)):
        same, z = EXAMPLES[name]
        raise ValueError(f"{name} = {value!r} is not a number: expected a number ({name} = {same}) or "
                         f"three numbers for x, y, z ({name} = [{same}, {same}, {z}]), without quotes")
    values = list(value)
    if len(values) != 3:
        raise ValueError(f"{name} needs 1 or 3 values (x, y, z), got {len(values)}")
    for axis, v in zip(AXES, values):
        if not _is_number(v):
            raise ValueError(f"{name}[{axis}] = {v!r} is not a number: write it without quotes")
        v = float(v)
        if not (math.isfinite(v) and low < v <= high):
            raise ValueError(
                f"{name}[{axis}] = {v:g} is out of range: expected {low:g} < {name} <= {high:g} {unit}"
            )
    return tuple(float(v) for v in values)


# strict: a TOML string is never read as a number (amax = "555" is an error, not 555 or [5, 5, 5]).
STRICT = ConfigDict(extra="forbid", frozen=True, strict=True)


class LimitsSection(BaseModel):
    """``[limits]``: per-axis kinematic limits of the feed drives."""

    model_config = STRICT

    vmax: tuple[float, float, float] = (80.0, 80.0, 80.0)
    amax: tuple[float, float, float] = (500.0, 500.0, 500.0)
    jmax: tuple[float, float, float] = (10000.0, 10000.0, 10000.0)

    @field_validator("vmax", "amax", "jmax", mode="before")
    @classmethod
    def _check(cls, value, info):
        return _axis_triple(info.field_name, value)

    def to_limits(self) -> Limits:
        return Limits(np.array(self.vmax), np.array(self.amax), np.array(self.jmax))


class PlannerOptions(BaseModel):
    """``[planner]``: how the planner and the emitter work, and the tolerance policy."""

    model_config = STRICT

    period: float = 0.001  # servo period, s
    tolerance: float = 0.2  # default G64 blending tolerance in force before any G64 P, mm
    rapid_tolerance: float = 0.5  # tolerance of G0 moves, mm
    exact_tolerance: float = 0.001  # G61 exact path: interpolation tolerance, mm
    control_points: int = 12  # cubic B-spline control points per planned piece
    max_window: int = 12  # most pieces in one rolling-horizon window
    exact_spans: int | None = None  # exact/stop/grid modes: spans N per smooth piece (None: from the piece)

    def tolerance_for(self, seg: Segment) -> float:
        """The path tolerance a segment is held to (mm), by the planner and the verifier alike:
        rapids the rapid tolerance, G61 the exact tolerance, G64 P its P (at least the exact
        tolerance), else the default."""
        if seg.kind == "rapid":
            return self.rapid_tolerance
        if seg.control.mode is PathMode.EXACT_PATH:
            return self.exact_tolerance
        p = seg.control.p
        return self.tolerance if p is None or p <= 0 else max(p, self.exact_tolerance)

    @field_validator("period")
    @classmethod
    def _period(cls, v):
        lo, hi = PERIOD_RANGE
        if not (math.isfinite(v) and lo <= v <= hi):
            raise ValueError(f"period = {v:g} s is out of range: expected {lo:g} <= period <= {hi:g} s")
        return v

    @field_validator("tolerance", "rapid_tolerance", "exact_tolerance")
    @classmethod
    def _tol(cls, v, info):
        if not (math.isfinite(v) and MIN_TOLERANCE <= v <= MAX_TOLERANCE):
            raise ValueError(
                f"{info.field_name} = {v:g} mm is out of range: expected "
                f"{MIN_TOLERANCE:g} <= {info.field_name} <= {MAX_TOLERANCE:g} mm "
                "(smaller tolerances are below what the numbers can resolve)"
            )
        return v

    @field_validator("control_points")
    @classmethod
    def _ctrl(cls, v):
        if not 6 <= v <= 40:
            raise ValueError(f"control_points = {v} is out of range: expected 6 <= control_points <= 40")
        return v

    @field_validator("exact_spans", mode="before")
    @classmethod
    def _spans(cls, v):
        if v is None:
            return v
        lo, hi = EXACT_SPANS_RANGE
        if isinstance(v, bool) or not isinstance(v, int):
            raise ValueError(f"exact_spans = {v!r} is not a whole number: expected an integer "
                             f"{lo} <= exact_spans <= {hi}")
        if not lo <= v <= hi:
            raise ValueError(f"exact_spans = {v} is out of range: expected {lo} <= exact_spans <= {hi}")
        return v

    @field_validator("max_window")
    @classmethod
    def _window(cls, v):
        if not 2 <= v <= 64:
            raise ValueError(f"max_window = {v} is out of range: expected 2 <= max_window <= 64")
        return v


class GcodeSection(BaseModel):
    """How programs are read ([gcode]): LinuxCNC's block delete switch, its tool table and
    SUBROUTINE_PATH. Relative paths in a machine file are relative to that file."""

    model_config = STRICT

    block_delete: bool = False
    tool_table: str | None = None
    subroutine_path: tuple[str, ...] = ()

    @field_validator("subroutine_path", mode="before")
    @classmethod
    def _folders(cls, v):
        folders = [v] if isinstance(v, str) else v
        if not isinstance(folders, (list, tuple)) or not all(isinstance(f, str) for f in folders):
            raise ValueError(f"subroutine_path = {v!r}: expected a folder or a list of folders (strings)")
        return tuple(folders)


class MachineConfig(BaseModel):
    model_config = STRICT

    limits: LimitsSection = LimitsSection()
    planner: PlannerOptions = PlannerOptions()
    drive: DriveSection = DriveSection()  # the feed drives `gcodetraj simulate` models
    gcode: GcodeSection = GcodeSection()

    def gcode_options(self):
        """The options gcode/load.py reads programs with."""
        from gcodetraj.gcode.options import GcodeOptions

        g = self.gcode
        return GcodeOptions(block_delete=g.block_delete, tool_table=g.tool_table,
                            subroutine_path=g.subroutine_path)


def _gcode_paths_from(path: str, data: dict) -> None:
    """[gcode] paths in a machine file are relative to the file, as LinuxCNC's INI paths."""
    section = data.get("gcode")
    if not isinstance(section, dict):
        return
    home = Path(path).resolve().parent
    if isinstance(section.get("tool_table"), str):
        section["tool_table"] = str(home / section["tool_table"])
    if isinstance(section.get("subroutine_path"), list):
        section["subroutine_path"] = [str(home / p) if isinstance(p, str) else p
                                      for p in section["subroutine_path"]]
    elif isinstance(section.get("subroutine_path"), str):
        section["subroutine_path"] = [str(home / section["subroutine_path"])]


def _field_names(model: type[BaseModel] | None, loc: tuple) -> list[str]:
    """The keys a model accepts at ``loc`` (a path of field names), [] where that is not a model."""
    for part in loc:
        field = model.model_fields.get(str(part)) if model is not None else None
        if field is None:
            return []
        kinds = typing.get_args(field.annotation) or (field.annotation,)
        model = next((k for k in kinds if isinstance(k, type) and issubclass(k, BaseModel)), None)
    return list(model.model_fields) if model is not None else []


def first_error(err: ValidationError) -> dict:
    """The error to report: an unknown key before anything else (a misspelt key also makes the
    real one "missing", and the unknown key is what the user typed)."""
    errors = err.errors()
    return next((e for e in errors if e["type"] == "extra_forbidden"), errors[0])


def validation_message(err: ValidationError, model: type[BaseModel] | None = None) -> str:
    """The reported pydantic error as "section.key: what is wrong", with the nearest accepted key
    for a misspelt one (``model``: the schema, to know the keys)."""
    e = first_error(err)
    loc = tuple(e["loc"])
    where = ".".join(str(p) for p in loc)
    if e["type"] == "extra_forbidden":
        known = _field_names(model, loc[:-1])
        near = difflib.get_close_matches(str(loc[-1]), known, n=1, cutoff=0.6)
        hint = (f": did you mean {near[0]!r}?" if near else
                f": expected one of {', '.join(known)}" if known else "")
        return f"{where}: unknown key{hint}"
    if e["type"] in ("float_type", "int_type", "bool_type", "string_type", "tuple_type"):
        expected = {"float_type": "a number", "int_type": "a whole number", "bool_type": "true or false",
                    "string_type": "a string", "tuple_type": "a list"}[e["type"]]
        return f"{where} = {e['input']!r}: expected {expected}" + (
            " (without quotes)" if isinstance(e["input"], str) else "")
    msg = e["msg"].removeprefix("Value error, ")
    return f"{where}: {msg}" if where and where not in msg else msg


def read_toml(path, what: str) -> dict:
    """A TOML file as a dict; unreadable or malformed files are a ConfigError naming the file."""
    name = str(path)
    try:
        return tomllib.loads(Path(path).read_text(encoding="utf-8"))
    except OSError as e:
        raise ConfigError(f"cannot read the {what}: {e.strerror}", SourceSpot(name)) from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as e:
        raise ConfigError(f"{what} is not valid TOML: {e}", SourceSpot(name)) from None


def _locate(path: str, loc: tuple, at_key: bool = False) -> SourceSpot:
    """Where ``[section] key = value`` sits in a TOML file (line, and column of the value or
    with ``at_key`` of the key); the file alone when it cannot be found (a dotted key, an
    inline table)."""
    try:
        lines = Path(path).read_text(encoding="utf-8").splitlines()
    except (OSError, UnicodeDecodeError):
        return SourceSpot(path)
    # the deepest table first: ("drive", "x", "kd") is key kd of [drive.x]
    for depth in range(len(loc) - 1, 0, -1):
        section, key = ".".join(str(p) for p in loc[:depth]), str(loc[depth])
        table = None
        for no, text in enumerate(lines, 1):
            bare = text.strip()
            if bare.startswith("[") and not bare.startswith("[["):
                table = ".".join(p.strip().strip('"') for p in bare.strip("[]").split("."))
                continue
            name, eq, _ = bare.partition("=")
            if eq and table == section and name.strip().strip('"') == key:
                if at_key:
                    return SourceSpot(path, no, len(text) - len(text.lstrip()) + 1, text)
                col = text.index("=") + 1
                col += len(text[col:]) - len(text[col:].lstrip())
                return SourceSpot(path, no, col + 1, text)
    return SourceSpot(path)


def load_machine(path: str | None, overrides: dict | None = None) -> MachineConfig:
    """Read a machine file (or the defaults) and apply flag overrides {"limits": {...}, "planner": {...}}.

    A bad value is reported at its place: ``FILE:LINE:COL`` in the machine file, or
    ``<command line>`` when a flag gave it."""
    data: dict = read_toml(path, "machine file") if path is not None else {}
    if path is not None:
        _gcode_paths_from(path, data)
    flagged = set()
    for section, values in (overrides or {}).items():
        merged = dict(data.get(section, {}))
        given = {k: v for k, v in values.items() if v is not None}
        merged.update(given)
        flagged.update((section, k) for k in given)
        data[section] = merged
    try:
        return MachineConfig.model_validate(data)
    except ValidationError as e:
        first = first_error(e)
        loc = tuple(first["loc"])
        message = validation_message(e, MachineConfig)
        if loc[:2] in flagged:
            raise UsageError(message, SourceSpot("<command line>")) from None
        spot = SourceSpot("<defaults>") if path is None else _locate(path, loc, at_key=first["type"] == "extra_forbidden")
        raise ConfigError(message, spot) from None
