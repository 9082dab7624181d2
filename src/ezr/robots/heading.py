"""The pelvis heading frame of the turning IKs: targets turned into it, the pelvis back.

Both IKs solve with the pelvis upright and facing +x (their compiled kinematics place it
at the origin, or at a position ``p``, with the identity orientation). A turning walk's
targets are turned into the pelvis heading frame, ``R_z(ψ)ᵀ x`` for the pelvis yaw ψ
(about the world origin), the soles' yaws are taken relative to ψ, and the solved pelvis
position is turned back, ``R_z(ψ) p``. A zero yaw changes no value, bit for bit.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ezr.errors import KinematicsError
from ezr.planning.frames import wrap_angle
from ezr.robots.ik_protocol import level_quats, yaw_quats

__all__ = [
    "Heading",
    "checked_pitch",
    "checked_targets",
    "checked_yaw",
    "heuristic_targets",
    "pelvis_pose",
    "pelvis_quats",
    "wrap_angle",
]

_FloatArray = NDArray[np.float64]


class Heading:
    """The pelvis yaws of a series of samples and their rotations.

    Args:
        psi: (N,) pelvis yaw in the world frame [rad].
    """

    def __init__(self, psi: _FloatArray) -> None:
        self.psi = psi
        self.cos = np.cos(psi)
        self.sin = np.sin(psi)

    def to_local(self, v: _FloatArray) -> _FloatArray:
        """(N, 3) world vectors ``v`` in the pelvis heading frame's axes, ``R_z(ψ)ᵀ v``."""
        return _rotate_z(v, self.cos, -self.sin)

    def to_world(self, v: _FloatArray) -> _FloatArray:
        """(N, 3) vectors of the pelvis heading frame in world axes, ``R_z(ψ) v``."""
        return _rotate_z(v, self.cos, self.sin)

    def rows(self, rows: slice) -> Heading:
        """The heading of some samples only (its rotations sliced, not recomputed)."""
        part = Heading.__new__(Heading)
        part.psi, part.cos, part.sin = self.psi[rows], self.cos[rows], self.sin[rows]
        return part

    def relative(self, yaw: _FloatArray) -> _FloatArray:
        """(N,) world yaws [rad] relative to the pelvis's, wrapped to [-π, π]."""
        return wrap_angle(yaw - self.psi)


def pelvis_quats(heading: Heading | None, n: int) -> _FloatArray:
    """(n, 4) pelvis quaternions (w, x, y, z): its yaw, the identity without a heading."""
    return level_quats(n) if heading is None else yaw_quats(heading.psi)


def _rotate_z(v: _FloatArray, cos: _FloatArray, sin: _FloatArray) -> _FloatArray:
    """(N, 3) vectors ``v`` turned about z by angles of cosines ``cos`` and sines ``sin``."""
    out = v.copy()
    out[:, 0] = cos * v[:, 0] - sin * v[:, 1]
    out[:, 1] = sin * v[:, 0] + cos * v[:, 1]
    return out


def checked_yaw(yaw: ArrayLike | None, n: int) -> _FloatArray | None:
    """The ``yaw`` argument of the IK methods as a (n, 3) array, or None without one.

    Args:
        yaw: (n, 3) pelvis, left sole and right sole yaw in the world frame [rad], or None.
        n: the number of samples.

    Raises:
        KinematicsError: a wrong shape or a non-finite value.
    """
    return _checked_angles("yaw", yaw, n, "pelvis, left sole, right sole")


def checked_pitch(pitch: ArrayLike | None, n: int) -> _FloatArray | None:
    """The ``pitch`` argument of the IK methods as a (n, 2) array, or None without one.

    Args:
        pitch: (n, 2) left and right soles' pitch about their lateral axes, toe down
            positive [rad], or None (level soles).
        n: the number of samples.

    Raises:
        KinematicsError: a wrong shape or a non-finite value.
    """
    return _checked_angles("pitch", pitch, n, "left, right")


def _checked_angles(name: str, value: ArrayLike | None, n: int, columns: str) -> _FloatArray | None:
    """``value`` as an (n, len(columns)) array of finite angles [rad], or None."""
    if value is None:
        return None
    a = np.asarray(value, dtype=float)
    width = columns.count(",") + 1
    if a.shape != (n, width):
        raise KinematicsError(
            f"{name} has shape {a.shape}: expected ({n}, {width}) ({columns}) [rad]"
        )
    if not np.all(np.isfinite(a)):
        raise KinematicsError(f"{name} contains non-finite values")
    return a


def checked_targets(n: int, **targets: ArrayLike) -> list[_FloatArray]:
    """The target arrays, in order, each checked to be finite and of shape (n, 3) [m].

    Raises:
        KinematicsError: an array of another shape or with a non-finite value (named).
    """
    arrays = []
    for name, value in targets.items():
        a = np.asarray(value, dtype=float)
        if a.shape != (n, 3):
            raise KinematicsError(f"{name} has shape {a.shape}: expected ({n}, 3)")
        if not np.all(np.isfinite(a)):
            raise KinematicsError(f"{name} contains non-finite values")
        arrays.append(a)
    return arrays


def heuristic_targets(
    com: _FloatArray,
    left: _FloatArray,
    right: _FloatArray,
    yaw: _FloatArray | None,
    pitch: _FloatArray | None = None,
) -> tuple[_FloatArray, Heading | None]:
    """The heuristic IK's targets (N, 10) and the pelvis heading (None without ``yaw``).

    Args:
        com: (N, 3) CoM targets, world [m].
        left: (N, 3) left sole targets [m].
        right: (N, 3) right sole targets [m].
        yaw: (N, 3) pelvis, left sole and right sole yaw, world [rad], or None.
        pitch: (N, 2) left and right soles' pitch, toe down positive [rad], or None (level).

    Returns:
        The targets ``P = [P_CR, P_LR]`` in the pelvis's axes [m], the right and left hip
        yaws [rad] (each sole's yaw relative to the pelvis's), the right and left soles'
        pitches [rad], and the heading.
    """
    targets = np.zeros((com.shape[0], 10))
    targets[:, 0:3] = com - right
    targets[:, 3:6] = left - right
    if pitch is not None:
        targets[:, 8], targets[:, 9] = pitch[:, 1], pitch[:, 0]
    if yaw is None:
        return targets, None
    heading = Heading(yaw[:, 0])
    targets[:, 0:3] = heading.to_local(targets[:, 0:3])
    targets[:, 3:6] = heading.to_local(targets[:, 3:6])
    targets[:, 6] = heading.relative(yaw[:, 2])
    targets[:, 7] = heading.relative(yaw[:, 1])
    return targets, heading


def pelvis_pose(
    right: _FloatArray, sole: _FloatArray, heading: Heading | None
) -> tuple[_FloatArray, _FloatArray]:
    """Pelvis positions (N, 3) [m] and quaternions (N, 4), world, from the right sole.

    ``right`` (N, 3) is its target (world), ``sole`` (N, 3) its position from the pelvis.
    """
    turned = sole if heading is None else heading.to_world(sole)
    return right - turned, pelvis_quats(heading, right.shape[0])
