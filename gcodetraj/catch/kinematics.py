"""Planar 3-link arm (revolute joints, base at the origin): forward and inverse kinematics, Jacobian.

The pose is (x, y, phi): end-effector position and orientation phi = q1 + q2 + q3.
Elbow "up" means q2 <= 0, "down" means q2 >= 0.
"""

from __future__ import annotations

import math

import numpy as np

TWO_PI = 2.0 * math.pi


def fk(links, q) -> np.ndarray:
    """End-effector (x, y) for joint rows q (..., 3)."""
    q = np.asarray(q, dtype=float)
    theta = np.cumsum(q, axis=-1)
    lengths = np.asarray(links, dtype=float)
    return np.stack([np.sum(lengths * np.cos(theta), axis=-1), np.sum(lengths * np.sin(theta), axis=-1)], axis=-1)


def fk_velocity(links, q, dq) -> np.ndarray:
    """End-effector (vx, vy) for joint rows q, dq (..., 3)."""
    q = np.asarray(q, dtype=float)
    theta = np.cumsum(q, axis=-1)
    omega = np.cumsum(np.asarray(dq, dtype=float), axis=-1)
    lengths = np.asarray(links, dtype=float)
    return np.stack([-np.sum(lengths * np.sin(theta) * omega, axis=-1),
                     np.sum(lengths * np.cos(theta) * omega, axis=-1)], axis=-1)


def jacobian(links, q) -> np.ndarray:
    """3x3 map from joint velocities to (vx, vy, phi_dot)."""
    theta = np.cumsum(np.asarray(q, dtype=float))
    lengths = np.asarray(links, dtype=float)
    sx, cy = lengths * np.sin(theta), lengths * np.cos(theta)
    # joint i moves every link from i on
    jx = -np.cumsum(sx[::-1])[::-1]
    jy = np.cumsum(cy[::-1])[::-1]
    return np.array([jx, jy, np.ones(3)])


def reach_excess(links, point, phi) -> float:
    """How far (m) the wrist point lies outside the annulus links 1-2 can reach; <= 0 means reachable."""
    l1, l2, l3 = links
    w = np.asarray(point, dtype=float) - l3 * np.array([math.cos(phi), math.sin(phi)])
    r = float(np.hypot(*w))
    return max(r - (l1 + l2), abs(l1 - l2) - r)


def ik(links, point, phi, elbow: str, near=None) -> np.ndarray | None:
    """Joint angles reaching (point, phi) with the given elbow; None if out of reach.

    Each angle is shifted by whole turns to lie nearest ``near`` (so a path does not
    jump by 2 pi where atan2 wraps).
    """
    l1, l2, l3 = links
    wx = point[0] - l3 * math.cos(phi)
    wy = point[1] - l3 * math.sin(phi)
    c2 = (wx * wx + wy * wy - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)
    if not -1.0 <= c2 <= 1.0:
        return None
    q2 = math.acos(c2) * (-1.0 if elbow == "up" else 1.0)
    q1 = math.atan2(wy, wx) - math.atan2(l2 * math.sin(q2), l1 + l2 * math.cos(q2))
    q = np.array([q1, q2, phi - q1 - q2])
    if near is not None:
        q = q - TWO_PI * np.round((q - np.asarray(near, dtype=float)) / TWO_PI)
    return q
