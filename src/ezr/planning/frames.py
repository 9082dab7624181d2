"""The horizontal frames of a walk: headings, and vectors between world and sole axes.

A single support's quantities (CoM, ZMP reference, velocities) are expressed in its
support sole's frame: the sole center as origin, axes turned by the sole's heading (yaw)
about the vertical. A zero yaw leaves every value bit for bit as it is, so a straight
walk is computed exactly as before headings existed.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "near",
    "quat_roll_pitch",
    "quat_yaw",
    "rotation",
    "rotation_vector",
    "to_support",
    "to_world",
    "wrap_angle",
]

_FloatArray = NDArray[np.float64]


def wrap_angle(angle: ArrayLike) -> Any:
    """Angles [rad] wrapped to [−π, π] (unchanged, bit for bit, where already inside)."""
    a = np.asarray(angle, dtype=float)
    return a - (2.0 * math.pi) * np.round(a / (2.0 * math.pi))


def near(angle: float, reference: float) -> float:
    """``angle`` plus the whole turns that bring it within π of ``reference`` [rad]."""
    return float(reference + wrap_angle(angle - reference))


def quat_yaw(w: ArrayLike, x: ArrayLike, y: ArrayLike, z: ArrayLike) -> Any:
    """The heading (yaw about the vertical, Z-Y-X) of quaternions (w, x, y, z) [rad]."""
    w, x, y, z = (np.asarray(v, dtype=float) for v in (w, x, y, z))
    return np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def quat_roll_pitch(w: float, x: float, y: float, z: float) -> tuple[float, float]:
    """The roll and pitch (Z-Y-X) of one unit quaternion (w, x, y, z) [rad].

    Its tilt in its heading's frame; scalars, for a control tick.
    """
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2.0 * (w * y - z * x))))
    return roll, pitch


def rotation(yaw: float) -> _FloatArray:
    """(2, 2) rotation of the horizontal plane by ``yaw`` [rad]: sole axes to world axes."""
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s], [s, c]])


def to_support(yaw: float, world: ArrayLike) -> _FloatArray:
    """(…, 2) world vectors (x, y) in the axes of a sole turned by ``yaw`` [rad]."""
    if yaw == 0.0:
        return np.array(world, dtype=float)
    return np.asarray(world, dtype=float) @ rotation(yaw)


def to_world(yaw: float, local: ArrayLike) -> _FloatArray:
    """(…, 2) vectors (x, y) in the axes of a sole turned by ``yaw`` [rad], in world axes."""
    if yaw == 0.0:
        return np.array(local, dtype=float)
    return np.asarray(local, dtype=float) @ rotation(yaw).T


def rotation_vector(rot: _FloatArray) -> _FloatArray:
    """Rotation vector (3,) of a rotation matrix close to the identity (world axes)."""
    skew = 0.5 * (rot - rot.T)
    vec = np.array([skew[2, 1], skew[0, 2], skew[1, 0]])
    s = np.linalg.norm(vec)
    if s < 1e-12:
        return vec
    c = 0.5 * (np.trace(rot) - 1.0)
    return vec * (np.arctan2(s, c) / s)
