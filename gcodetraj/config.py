"""Machine limits and planner options, validated by pydantic.

A machine file is TOML with a ``[limits]`` and a ``[planner]`` table (see samples/machine.toml).
Command-line flags override it. Every message names the quantity, the axis, the value and the
accepted range.
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

import numpy as np
from pydantic import BaseModel, ConfigDict, ValidationError, field_validator

from gcodetraj.errors import ConfigError, SourceSpot
from gcodetraj.geometry.base import PathMode, Segment
from gcodetraj.limits import Limits

AXES = ("x", "y", "z")

# Accepted ranges: (low, high) in the quantity's unit; low is exclusive.
RANGES = {
    "vmax": (0.0, 1e5, "mm/s"),
    "amax": (0.0, 1e7, "mm/s^2"),
    "jmax": (0.0, 1e10, "mm/s^3"),
}
PERIOD_RANGE = (1e-5, 0.1)  # s: 10 us .. 100 ms
# Below this the solver's feasibility tolerance and float rounding of mm coordinates swamp it.
MIN_TOLERANCE = 1e-6  # mm
MAX_TOLERANCE = 100.0  # mm
EXACT_SPANS_RANGE = (4, 400)  # knot spans N of alpha per smooth piece in exact mode


def _axis_triple(name: str, value) -> tuple[float, float, float]:
    low, high, unit = RANGES[name]
    if isinstance(value, (int, float)):
        value = [value] * 3
    values = list(value)
    if len(values) != 3:
        raise ValueError(f"{name} needs 1 or 3 values (x, y, z), got {len(values)}")
    for axis, v in zip(AXES, values):
        v = float(v)
        if not (math.isfinite(v) and low < v <= high):
            raise ValueError(
                f"{name}[{axis}] = {v:g} is out of range: expected {low:g} < {name} <= {high:g} {unit}"
            )
    return tuple(float(v) for v in values)


class LimitsSection(BaseModel):
    """``[limits]``: per-axis kinematic limits of the feed drives."""

    model_config = ConfigDict(extra="forbid", frozen=True)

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

    model_config = ConfigDict(extra="forbid", frozen=True)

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


class MachineConfig(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    limits: LimitsSection = LimitsSection()
    planner: PlannerOptions = PlannerOptions()


def validation_message(err: ValidationError) -> str:
    """The first pydantic error as "section.key: what is wrong"."""
    e = err.errors()[0]
    where = ".".join(str(p) for p in e["loc"])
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
    if len(loc) < 2:
        return SourceSpot(path)
    section, key = str(loc[0]), str(loc[1])
    table = None
    for no, text in enumerate(lines, 1):
        bare = text.strip()
        if bare.startswith("[") and not bare.startswith("[["):
            table = bare.strip("[]").strip().strip('"')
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
        first = e.errors()[0]
        loc = tuple(first["loc"])
        if path is None or loc[:2] in flagged:
            spot = SourceSpot("<command line>")
        else:
            spot = _locate(path, loc, at_key=first["type"] == "extra_forbidden")
        raise ConfigError(validation_message(e), spot) from None
