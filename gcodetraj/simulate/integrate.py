"""The time loop: a sampled position controller reads the setpoint table and drives the axes.

Every controller tick (sample_period ts): the encoder reading y (the motor position rounded to
the encoder step, counted from the start position as an incremental encoder homed there), the
error e = r - y against the setpoint r interpolated between table rows, the command

    u = kp e + kd d + ki sum(e) ts + kvf v_ref + kaf a_ref + compensation,
    d = (e_k - e_k-1) / ts  (derivative "error")  or  -(y_k - y_k-1) / ts  ("measurement"),
    compensation = c/m v_ref and/or Fc/m sign(v_ref)  (friction_compensation),

clipped to the force limit and held until the next tick (zero-order hold). The linear part of
the axis moves by its exact ZOH step (model.Plant.zoh). Coulomb friction is applied by fixed
sub-steps of ts / SUBSTEPS with the friction force frozen over each (Karnopp's model): at zero
velocity it holds the axis while the other forces stay below Fc (stick), and a sub-step whose
velocity changes sign ends at zero velocity, to be released by the next one. The error of a
frozen sub-step is at most Fc/m h^2 per reversal (0.5 nm with the defaults). Without Coulomb
friction there are no sub-steps and the loop is exact for the sampled controller.

The axes are independent: each runs its own loop over the ticks, in plain floats (a 4-state
step is 20 multiplications; numpy's call overhead on arrays this small costs more), everything
that depends on the setpoints alone (interpolation, feed-forward, compensation) vectorised
beforehand. While the axis slides, a whole tick is one exact step with the friction force of
its sign; only a tick in which the velocity reaches zero, or starts stuck, takes the sub-steps
(a tick that a rigid axis starts stuck with the command below Fc/m is skipped: nothing moves).
An axis whose setpoints never change stays exactly at rest (its encoder reads zero error) and
is not stepped.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from gcodetraj.simulate.model import friction_per_mass, plant
from gcodetraj.simulate.params import AxisDrive

SUBSTEPS = 4  # friction sub-steps of a controller tick in which the velocity reaches zero


@dataclass(frozen=True)
class Reference:
    """The setpoint table's rows: t (n,), p, v, a (n, 3)."""

    t: np.ndarray
    p: np.ndarray
    v: np.ndarray
    a: np.ndarray


@dataclass(frozen=True)
class Response:
    """At every controller tick t (k,): setpoint, tool position and command (mm/s^2), all (k, 3)."""

    t: np.ndarray
    setpoint: np.ndarray
    actual: np.ndarray
    command: np.ndarray
    saturated: np.ndarray  # (3,) share of ticks at the force limit

    @property
    def error(self) -> np.ndarray:
        """Following error setpoint - tool position, (k, 3) mm."""
        return self.setpoint - self.actual


def tick_times(duration: float, ts: float) -> np.ndarray:
    """0, ts, 2 ts, ... up to the first tick at or after ``duration``."""
    return np.arange(math.ceil(duration / ts - 1e-9) + 1) * ts


def setpoints(ref: Reference, t: np.ndarray, interpolation: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Position, velocity and acceleration setpoints at the ticks; the last row holds after the end."""
    if interpolation == "hold":
        row = np.clip(np.searchsorted(ref.t, t * (1 + 1e-12), side="right") - 1, 0, len(ref.t) - 1)
        return ref.p[row], ref.v[row], ref.a[row]
    return tuple(np.column_stack([np.interp(t, ref.t, col[:, k]) for k in range(3)])
                 for col in (ref.p, ref.v, ref.a))


def simulate(ref: Reference, drives: list[AxisDrive], ts: float, interpolation: str = "linear",
             substeps: int = SUBSTEPS) -> Response:
    """Run the three axes' loops over the table; the machine starts at rest at the first row."""
    t = tick_times(float(ref.t[-1]), ts)
    r, vr, ar = setpoints(ref, t, interpolation)
    start = r[0].copy()
    actual = np.repeat(start[None, :], len(t), axis=0)
    command = np.zeros_like(r)
    saturated = np.zeros(3)
    ff = _feedforward(drives, vr, ar)
    for k in range(3):
        if np.any(r[:, k] != start[k]) or np.any(vr[:, k]) or np.any(ar[:, k]):
            x, u = _axis(r[:, k] - start[k], ff[:, k], drives[k], ts, substeps)
            actual[:, k] = x + start[k]
            command[:, k] = u
            saturated[k] = np.mean(np.abs(u) >= friction_per_mass(drives[k])[2] * (1 - 1e-12))
    return Response(t, r, actual, command, saturated)


def _feedforward(drives: list[AxisDrive], vr: np.ndarray, ar: np.ndarray) -> np.ndarray:
    """The command's terms that depend on the setpoints alone, (k, 3)."""
    out = np.empty_like(vr)
    for i, d in enumerate(drives):
        b, fc, _ = friction_per_mass(d)
        comp = d.friction_compensation
        out[:, i] = (d.velocity_feedforward * vr[:, i] + d.acceleration_feedforward * ar[:, i]
                     + (b * vr[:, i] if "viscous" in comp else 0.0)
                     + (fc * np.sign(vr[:, i]) if "coulomb" in comp else 0.0))
    return out


def _step(z, m, g, w):
    """One exact ZOH step z' = m z + g w of a 4-state axis (m flat, row-major)."""
    x0, x1, x2, x3 = z
    return (m[0] * x0 + m[1] * x1 + m[2] * x2 + m[3] * x3 + g[0] * w,
            m[4] * x0 + m[5] * x1 + m[6] * x2 + m[7] * x3 + g[1] * w,
            m[8] * x0 + m[9] * x1 + m[10] * x2 + m[11] * x3 + g[2] * w,
            m[12] * x0 + m[13] * x1 + m[14] * x2 + m[15] * x3 + g[3] * w)


def _axis(r, ff, d: AxisDrive, ts: float, substeps: int):
    """One axis's loop: tool positions and commands at the ticks, r relative to the start."""
    p = plant(d)
    whole, fine = p.zoh(ts), p.zoh(ts / substeps)
    m, g = tuple(whole[0].ravel()), tuple(whole[1])
    ms, gs = tuple(fine[0].ravel()), tuple(fine[1])
    _, fc, umax = friction_per_mass(d)
    a1 = tuple(0.0 if i == 1 else float(a) for i, a in enumerate(p.A[1]))  # motor side at zero velocity
    b1 = float(p.B[1])
    tool, q, on_error, rigid = p.tool, d.encoder_resolution, d.derivative == "error", p.rigid
    kp, kd, ki = d.kp, d.kd / ts, d.ki
    z = (0.0, 0.0, 0.0, 0.0)
    e_prev = y_prev = integral = 0.0
    xs, us = [0.0] * len(r), [0.0] * len(r)
    for k, (rk, fk) in enumerate(zip(r.tolist(), ff.tolist())):
        xs[k] = z[tool]
        y = math.floor(z[0] / q + 0.5) * q if q > 0 else z[0]
        e = rk - y
        integral += ts * e
        u = kp * e + kd * ((e - e_prev) if on_error else (y_prev - y)) + ki * integral + fk
        u = us[k] = min(max(u, -umax), umax)
        e_prev, y_prev = e, y
        v = z[1]
        if fc == 0.0:
            z = _step(z, m, g, u)
            continue
        if v == 0.0 and rigid and abs(u) <= fc:  # held by friction the whole tick: nothing moves
            continue
        if v != 0.0:  # sliding: exact while the friction force keeps its sign over the tick
            nz = _step(z, m, g, u - math.copysign(fc, v))
            if (nz[1] > 0.0) == (v > 0.0) and nz[1] != 0.0:
                z = nz
                continue
        for _ in range(substeps):  # a reversal or a stick inside this tick: fixed sub-steps
            z = _friction_substep(z, ms, gs, u, fc, a1, b1)
    return np.array(xs), np.array(us)


def _friction_substep(z, m, g, u, fc, a1, b1):
    v = z[1]
    if v == 0.0:  # stuck: friction holds up to fc against the other forces on the motor side
        free = a1[0] * z[0] + a1[2] * z[2] + a1[3] * z[3] + b1 * u
        return _step(z, m, g, u - min(max(free / b1, -fc), fc))
    nz = _step(z, m, g, u - math.copysign(fc, v))
    if (nz[1] > 0.0) != (v > 0.0):  # the velocity reached zero inside the sub-step: stop there
        nz = (nz[0], 0.0, nz[2], nz[3])
    return nz
