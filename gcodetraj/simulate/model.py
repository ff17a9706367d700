"""One axis's feed drive as sampled state space, and the stability check of its position loop.

Units: mm, s; the input u is the drive force per unit of moving mass (mm/s^2), so that the
gains are the thesis's (kp in 1/s^2, kd in 1/s). Plant, linear part:

- rigid: state (x, v), m v' = m u - c v;
- two-mass (resonance_hz > 0): state (x1, v1, x2, v2), motor side m1 = (1 - lambda) m with the
  friction and the encoder, tool side m2 = lambda m beyond a spring k and damper d whose
  free-free mode is resonance_hz with resonance_damping: k = mu w^2, d = 2 zeta mu w,
  mu = m1 m2 / m. The tool position x2 is what cuts.

Coulomb friction, encoder quantisation and saturation are the non-linear parts; they are
applied by the time loop (integrate.py) between exact zero-order-hold steps of this linear part.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm

from gcodetraj.errors import ConfigError
from gcodetraj.simulate.params import AxisDrive

STATES = 4  # every axis is held as (x1, v1, x2, v2); a rigid axis leaves x2, v2 at zero
L1_HORIZON = 400_000  # samples of the impulse response summed for the quantisation bound


@dataclass(frozen=True)
class Plant:
    """The linear part of one axis in continuous time: x' = A x + B (u - f), f the friction per unit mass."""

    A: np.ndarray  # (4, 4)
    B: np.ndarray  # (4,)
    tool: int  # index of the tool position (0 rigid, 2 two-mass)
    rigid: bool

    def zoh(self, h: float) -> tuple[np.ndarray, np.ndarray]:
        """(Phi, Gamma): the exact step of length h with the input held constant."""
        M = np.zeros((STATES + 1, STATES + 1))
        M[:STATES, :STATES], M[:STATES, STATES] = self.A, self.B
        E = expm(M * h)
        return E[:STATES, :STATES], E[:STATES, STATES]


def plant(d: AxisDrive) -> Plant:
    A = np.zeros((STATES, STATES))
    B = np.zeros(STATES)
    b = d.viscous / d.mass  # 1/s: N s/m over kg; the same in mm
    if d.resonance_hz <= 0:
        A[0, 1], A[1, 1], B[1] = 1.0, -b, 1.0
        return Plant(A, B, 0, True)
    m1, m2 = (1 - d.load_fraction) * d.mass, d.load_fraction * d.mass
    mu, w = m1 * m2 / d.mass, 2 * math.pi * d.resonance_hz
    k, damp = mu * w * w, 2 * d.resonance_damping * mu * w
    A[0, 1] = A[2, 3] = 1.0
    A[1] = [-k / m1, -(d.viscous + damp) / m1, k / m1, damp / m1]
    A[3] = [k / m2, damp / m2, -k / m2, -damp / m2]
    B[1] = d.mass / m1
    return Plant(A, B, 2, False)


def friction_per_mass(d: AxisDrive) -> tuple[float, float, float]:
    """(viscous 1/s, Coulomb mm/s^2, force limit mm/s^2) per unit of moving mass (1 N/kg = 1000 mm/s^2)."""
    return d.viscous / d.mass, 1000.0 * d.coulomb / d.mass, 1000.0 * d.force_limit / d.mass


def closed_loop(d: AxisDrive, ts: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The sampled loop without friction steps, quantisation or saturation, as z' = M z + N n:
    z = (plant state, last measurement, integral of the error if ki > 0), n the measurement
    noise; returns (M, N, the row that reads the tool position). Its eigenvalues are the
    closed-loop poles; both derivative modes share them (they differ only in zeros)."""
    p = plant(d)
    phi, gam = p.zoh(ts)
    s = 2 if p.rigid else STATES  # a rigid axis's padding states are not part of the loop
    phi, gam = phi[:s, :s], gam[:s]
    pid = d.ki > 0
    n = s + 1 + pid
    c = np.zeros(s)
    c[0] = 1.0
    gain = d.kp + d.kd / ts + d.ki * ts  # u = -gain y + (kd / ts) y_prev + ki I_prev
    M = np.zeros((n, n))
    N = np.zeros(n)
    M[:s, :s] = phi - np.outer(gam, gain * c)
    M[:s, s] = gam * d.kd / ts
    N[:s] = -gam * gain
    M[s, :s], N[s] = c, 1.0
    if pid:
        M[:s, s + 1] = gam * d.ki
        M[s + 1, :s], M[s + 1, s + 1], N[s + 1] = -ts * c, 1.0, -ts
    out = np.zeros(n)
    out[p.tool] = 1.0
    return M, N, out


def spectral_radius(d: AxisDrive, ts: float) -> tuple[float, complex]:
    """Largest |pole| of the sampled loop, and that pole."""
    poles = np.linalg.eigvals(closed_loop(d, ts)[0])
    i = int(np.argmax(np.abs(poles)))
    return float(abs(poles[i])), complex(poles[i])


def check_stable(d: AxisDrive, ts: float, axis: str, where) -> None:
    """Raise a ConfigError saying why, if the sampled position loop of ``axis`` is not asymptotically stable."""
    radius, pole = spectral_radius(d, ts)
    if radius < 1.0 - 1e-12:
        return
    hz = abs(math.atan2(pole.imag, pole.real)) / (2 * math.pi * ts)
    head = (f"the position loop of axis {axis} is unstable with [drive] kp = {d.kp:g}, kd = {d.kd:g}, ki = {d.ki:g} "
            f"at sample_period = {ts:g} s: a closed-loop pole at |z| = {radius:.6g} ({hz:.4g} Hz)")
    raise ConfigError(f"{head}; {_why(d, ts)}", where)


def _why(d: AxisDrive, ts: float) -> str:
    b = d.viscous / d.mass
    damping = d.kd + b
    # Routh-Hurwitz of the rigid loop s^3 + (kd + b) s^2 + kp s + ki in continuous time
    if damping <= 0:
        return "nothing damps the loop (kd = 0 and no viscous friction): give kd > 0"
    if d.ki >= damping * d.kp:
        return (f"the gains are unstable even in continuous time: ki must be below kp (kd + c/m) = "
                f"{damping * d.kp:.6g} 1/s^3 (Routh-Hurwitz), lower ki")
    if d.resonance_hz > 0 and spectral_radius(d.model_copy(update={"resonance_hz": 0.0}), ts)[0] < 1.0:
        return (f"a rigid axis would be stable; the resonance at {d.resonance_hz:g} Hz (damping "
                f"{d.resonance_damping:g}) is driven unstable: lower kd and kp, or add damping")
    lo, hi = 0.0, 1.0  # the gains scaled by f are stable for small f: find the largest such f
    for _ in range(50):
        f = (lo + hi) / 2
        scaled = d.model_copy(update={"kp": d.kp * f, "kd": d.kd * f, "ki": d.ki * f * f})
        lo, hi = (f, hi) if spectral_radius(scaled, ts)[0] < 1.0 else (lo, f)
    return (f"the gains are stable in continuous time but too high for this sampling (kd ts = {d.kd * ts:.3g}, "
            f"kp ts^2 = {d.kp * ts * ts:.3g}): the loop is stable up to about kp = {d.kp * lo:.4g}, "
            f"kd = {d.kd * lo:.4g}, or sample faster")


def quantisation_bound(d: AxisDrive, ts: float) -> float:
    """Largest change of the tool position a measurement error of at most one encoder half-step can
    cause in the linear loop: q/2 times the l1 norm of the noise-to-tool impulse response."""
    if d.encoder_resolution <= 0:
        return 0.0
    M, N, out = closed_loop(d, ts)
    total, z = 0.0, N.copy()
    for _ in range(L1_HORIZON):
        h = out @ z
        total += abs(h)
        if np.abs(z).max() < 1e-15 * max(total, 1e-300):
            break
        z = M @ z
    return total * d.encoder_resolution / 2
