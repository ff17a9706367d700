"""The catch specification (TOML), validated by pydantic; see samples/catch.toml.

Every message names the quantity, the joint or axis, the value and the accepted range.
"""

from __future__ import annotations

import math
from typing import Literal

from pydantic import BaseModel, ConfigDict, ValidationError, field_validator, model_validator

from gcodetraj.config import read_toml, validation_message
from gcodetraj.errors import ConfigError, SourceSpot

JOINTS = ("1", "2", "3")
XY = ("x", "y")


def _vector(name: str, value, labels, low: float, high: float, unit: str, low_open: bool = False):
    """A finite vector of len(labels) numbers in [low, high] (or (low, high] when low_open)."""
    if isinstance(value, (str, bytes)) or not hasattr(value, "__len__"):
        raise ValueError(f"{name} needs {len(labels)} numbers, got {value!r}")
    if len(value) != len(labels):
        raise ValueError(f"{name} needs {len(labels)} numbers ({', '.join(labels)}), got {len(value)}")
    out = []
    for label, v in zip(labels, value):
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise ValueError(f"{name}[{label}] = {v!r} is not a number")
        v = float(v)
        ok = math.isfinite(v) and (low < v if low_open else low <= v) and v <= high
        if not ok:
            rel = "<" if low_open else "<="
            raise ValueError(f"{name}[{label}] = {v:g} is out of range: expected {low:g} {rel} {name} <= {high:g} {unit}")
        out.append(v)
    return tuple(out)


def _scalar(name: str, v, low: float, high: float, unit: str) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise ValueError(f"{name} = {v!r} is not a number")
    v = float(v)
    if not (math.isfinite(v) and low < v <= high):
        raise ValueError(f"{name} = {v:g} is out of range: expected {low:g} < {name} <= {high:g} {unit}")
    return v


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class Arm(_Strict):
    links: tuple[float, float, float]  # m
    vmax: tuple[float, float, float]  # rad/s
    amax: tuple[float, float, float]  # rad/s^2
    q_min: tuple[float, float, float] | None = None  # rad, optional joint ranges
    q_max: tuple[float, float, float] | None = None
    elbow: Literal["up", "down"] = "up"  # up: q2 <= 0, down: q2 >= 0

    @field_validator("links", mode="before")
    @classmethod
    def _links(cls, v):
        return _vector("arm.links", v, JOINTS, 0.0, 10.0, "m", low_open=True)

    @field_validator("vmax", mode="before")
    @classmethod
    def _vmax(cls, v):
        return _vector("arm.vmax", v, JOINTS, 0.0, 1e4, "rad/s", low_open=True)

    @field_validator("amax", mode="before")
    @classmethod
    def _amax(cls, v):
        return _vector("arm.amax", v, JOINTS, 0.0, 1e7, "rad/s^2", low_open=True)

    @field_validator("q_min", "q_max", mode="before")
    @classmethod
    def _range(cls, v, info):
        return None if v is None else _vector(f"arm.{info.field_name}", v, JOINTS, -100.0, 100.0, "rad")

    @model_validator(mode="after")
    def _ranges(self):
        if (self.q_min is None) != (self.q_max is None):
            raise ValueError("arm.q_min and arm.q_max go together: give both or neither")
        if self.q_min is not None:
            for j, lo, hi in zip(JOINTS, self.q_min, self.q_max):
                if not lo < hi:
                    raise ValueError(f"arm.q_min[{j}] = {lo:g} must be below arm.q_max[{j}] = {hi:g} rad")
        return self


class Workspace(_Strict):
    x: tuple[float, float]  # m, [min, max] of the end-effector
    y: tuple[float, float]

    @field_validator("x", "y", mode="before")
    @classmethod
    def _box(cls, v, info):
        lo, hi = _vector(f"workspace.{info.field_name}", v, ("min", "max"), -100.0, 100.0, "m")
        if not lo < hi:
            raise ValueError(f"workspace.{info.field_name} = [{lo:g}, {hi:g}] m: expected min < max")
        return lo, hi


class Initial(_Strict):
    q: tuple[float, float, float]  # rad
    dq: tuple[float, float, float] = (0.0, 0.0, 0.0)  # rad/s
    ddq: tuple[float, float, float] = (0.0, 0.0, 0.0)  # rad/s^2

    @field_validator("q", mode="before")
    @classmethod
    def _q(cls, v):
        return _vector("initial.q", v, JOINTS, -100.0, 100.0, "rad")

    @field_validator("dq", mode="before")
    @classmethod
    def _dq(cls, v):
        return _vector("initial.dq", v, JOINTS, -1e4, 1e4, "rad/s")

    @field_validator("ddq", mode="before")
    @classmethod
    def _ddq(cls, v):
        return _vector("initial.ddq", v, JOINTS, -1e7, 1e7, "rad/s^2")


class Catch(_Strict):
    time: float  # s, predicted catch time t_c
    position: tuple[float, float]  # m
    velocity: tuple[float, float]  # m/s, the object's velocity at the catch
    orientation: float | None = None  # rad; None: chosen to minimise joint motion

    @field_validator("time", mode="before")
    @classmethod
    def _time(cls, v):
        return _scalar("catch.time", v, 0.0, 100.0, "s")

    @field_validator("position", mode="before")
    @classmethod
    def _pos(cls, v):
        return _vector("catch.position", v, XY, -100.0, 100.0, "m")

    @field_validator("velocity", mode="before")
    @classmethod
    def _vel(cls, v):
        vx, vy = _vector("catch.velocity", v, XY, -1e3, 1e3, "m/s")
        if math.hypot(vx, vy) < 1e-6:
            raise ValueError(f"catch.velocity = ({vx:g}, {vy:g}) m/s: expected a moving object, |v| >= 1e-06 m/s")
        return vx, vy

    @field_validator("orientation", mode="before")
    @classmethod
    def _phi(cls, v):
        if v is None:
            return None
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not (math.isfinite(v) and abs(v) <= 100.0):
            raise ValueError(f"catch.orientation = {v!r} is out of range: expected -100 <= orientation <= 100 rad")
        return float(v)


class ObjectSpec(_Strict):
    mass: float  # kg

    @field_validator("mass", mode="before")
    @classmethod
    def _mass(cls, v):
        return _scalar("object.mass", v, 0.0, 1e4, "kg")


class CatchSpec(_Strict):
    arm: Arm
    workspace: Workspace
    initial: Initial
    catch: Catch
    object: ObjectSpec

    @model_validator(mode="after")
    def _consistent(self):
        arm, ini, c, ws = self.arm, self.initial, self.catch, self.workspace
        for j, v, lim in zip(JOINTS, ini.dq, arm.vmax):
            if abs(v) > lim:
                raise ValueError(f"initial.dq[{j}] = {v:g} rad/s exceeds the limit arm.vmax[{j}] = {lim:g} rad/s")
        for j, a, lim in zip(JOINTS, ini.ddq, arm.amax):
            if abs(a) > lim:
                raise ValueError(f"initial.ddq[{j}] = {a:g} rad/s^2 exceeds the limit arm.amax[{j}] = {lim:g} rad/s^2")
        if arm.q_min is not None:
            for j, q, lo, hi in zip(JOINTS, ini.q, arm.q_min, arm.q_max):
                if not lo <= q <= hi:
                    raise ValueError(f"initial.q[{j}] = {q:g} rad is out of range: expected {lo:g} <= q <= {hi:g} rad")
        for axis, p, (lo, hi) in zip(XY, c.position, (ws.x, ws.y)):
            if not lo <= p <= hi:
                raise ValueError(f"catch.position[{axis}] = {p:g} m is outside the workspace: expected {lo:g} <= {axis} <= {hi:g} m")
        return self


def load_catch_spec(path) -> CatchSpec:
    """Read and validate a catch specification; any defect is a ConfigError naming the file."""
    return parse_catch_spec(read_toml(path, "catch specification"), str(path))


def parse_catch_spec(data: dict, source: str = "<catch spec>") -> CatchSpec:
    try:
        return CatchSpec.model_validate(data)
    except ValidationError as e:
        raise ConfigError(validation_message(e, CatchSpec), SourceSpot(source)) from None
