"""The machine file's ``[drive]`` section: the feed-drive model `gcodetraj simulate` runs.

    [drive]                      # every axis (the defaults are the thesis's set-up, ch. 3.5.5 and 4.5.4)
    kp = 10000.0                 # 1/s^2
    kd = 200.0                   # 1/s
    [drive.z]                    # only what differs on one axis
    mass = 35.0

Gains are per unit of moving mass, as the thesis gives them: the controller's output is an
acceleration command (mm/s^2) and the force is mass x that. Physical quantities are SI (kg, N,
N s/m); positions are mm. Every value is range-checked here, so that a bad one is reported at
its place in the file (config.load_machine); whether the gains make a stable loop is decided
later, on the sampled loop (simulate/model.py), because it depends on several fields at once.
"""

from __future__ import annotations

import math
from typing import Literal

from pydantic import BaseModel, ConfigDict, create_model, field_validator

AXES = ("x", "y", "z")

# field: (low, high, unit, low is allowed)
RANGES = {
    "mass": (0.0, 1e5, "kg", False),
    "viscous": (0.0, 1e7, "N s/m", True),
    "coulomb": (0.0, 1e6, "N", True),
    "force_limit": (0.0, 1e9, "N", False),
    "kp": (0.0, 1e10, "1/s^2", False),
    "kd": (0.0, 1e6, "1/s", True),
    "ki": (0.0, 1e14, "1/s^3", True),
    "velocity_feedforward": (0.0, 1e6, "1/s", True),
    "acceleration_feedforward": (0.0, 10.0, "(fraction of m a_ref)", True),
    "encoder_resolution": (0.0, 1.0, "mm", True),
    "resonance_hz": (0.0, 1e5, "Hz", True),
    "resonance_damping": (0.0, 10.0, "", True),
    "load_fraction": (0.0, 1.0, "", False),
    "sample_period": (1e-6, 0.01, "s", True),
}


def _in_range(value, info):
    if value is None or info.field_name not in RANGES:
        return value
    low, high, unit, closed = RANGES[info.field_name]
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"{info.field_name} = {value!r} is not a number: expected "
                         f"{low:g} {'<=' if closed else '<'} {info.field_name} <= {high:g} {unit}".rstrip())
    v = float(value)
    ok = math.isfinite(v) and (low <= v if closed else low < v) and v <= high
    if not ok:
        raise ValueError(f"{info.field_name} = {v:g} is out of range: expected "
                         f"{low:g} {'<=' if closed else '<'} {info.field_name} <= {high:g} {unit}".rstrip())
    if info.field_name == "load_fraction" and v >= 1.0:
        raise ValueError(f"load_fraction = {v:g} is out of range: expected 0 < load_fraction < 1 "
                         "(the share of the moving mass beyond the spring)")
    return v


Derivative = Literal["error", "measurement"]
Compensation = Literal["none", "viscous", "coulomb", "viscous+coulomb"]


class AxisDrive(BaseModel):
    """One axis's drive: mechanics, position controller, encoder."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    # mechanics: moving mass (for a rotary drive J (2 pi / lead)^2), friction, actuator
    mass: float = 20.0  # kg
    viscous: float = 100.0  # N s/m
    coulomb: float = 4.0  # N
    force_limit: float = 200.0  # N, actuator saturation
    # position loop, per unit mass: a = kp e + kd d + ki int(e) + feed-forward + friction compensation
    kp: float = 10000.0  # 1/s^2
    kd: float = 200.0  # 1/s
    ki: float = 0.0  # 1/s^3 (PID when > 0)
    derivative: Derivative = "error"  # d = de/dt ("error") or -dx/dt ("measurement")
    velocity_feedforward: float = 0.0  # 1/s: + kvf v_ref
    acceleration_feedforward: float = 0.0  # + kaf a_ref (1: the whole inertia force)
    friction_compensation: Compensation = "viscous"  # from the reference velocity, with the model's own c, Fc
    encoder_resolution: float = 76.29e-6  # mm (0: ideal measurement)
    # optional structural resonance: a two-mass model, the tool beyond a spring
    resonance_hz: float = 0.0  # Hz, the free-free mode (0: a rigid axis)
    resonance_damping: float = 0.05  # damping ratio of that mode
    load_fraction: float = 0.5  # share of the moving mass on the tool side of the spring

    _ranges = field_validator("*", mode="before")(_in_range)


# ``[drive.x]`` (y, z): the same fields, each optional (only what differs on that axis).
AxisOverride = create_model(
    "AxisOverride", __config__=ConfigDict(extra="forbid", frozen=True),
    __validators__={"ranges": field_validator("*", mode="before")(_in_range)},
    **{name: (f.annotation | None, None) for name, f in AxisDrive.model_fields.items()})


class DriveSection(AxisDrive):
    """``[drive]``: every axis's drive, the controller's sampling and how it reads the table."""

    sample_period: float = 0.0002  # s, position-loop sampling (the table is read at this rate)
    interpolation: Literal["linear", "hold"] = "linear"  # setpoints between table rows
    x: AxisOverride = AxisOverride()
    y: AxisOverride = AxisOverride()
    z: AxisOverride = AxisOverride()

    def axis(self, name: str) -> AxisDrive:
        """The drive of axis ``name``: this section's values with ``[drive.NAME]`` laid over them."""
        base = {k: getattr(self, k) for k in AxisDrive.model_fields}
        base.update(getattr(self, name).model_dump(exclude_none=True))
        return AxisDrive(**base)

    def axes(self) -> list[AxisDrive]:
        return [self.axis(a) for a in AXES]
