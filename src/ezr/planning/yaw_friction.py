"""The yaw moment a motion needs at the support sole against what friction can give.

In single support the floor must supply, about the vertical through the ZMP ``p``, the
moment

    M_z = L̇_z + m [(c_x − p_x) c̈_y − (c_y − p_y) c̈_x]

(``L̇_z`` the whole robot's angular momentum rate about its CoM ``c``): the swing leg's
and the pelvis's turning, and the horizontal force's moment arm. Dry friction on a flat
sole can resist, at most, ``μ F_z ρ`` with ``ρ`` the mean distance of the contact area
from ``p`` (uniform pressure over the sole rectangle, every point's friction at its
limit and opposing a rotation about ``p``). The margin ``1 − max |M_z| / (μ F_z ρ)`` is
positive when friction holds the foot everywhere, negative when the motion would spin
the support foot.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ezr.planning.dynamics_kernel import _jit

__all__ = ["mean_distance", "yaw_friction_margin"]

_FloatArray = NDArray[np.float64]

#: Grid points per sole side of the mean-distance quadrature (midpoint rule).
_GRID = 24


def mean_distance(point: _FloatArray, half: _FloatArray) -> _FloatArray:
    """(N,) mean distance of a sole rectangle's area from points in its frame [m].

    The midpoint rule on a :data:`_GRID` × :data:`_GRID` grid over the rectangle.

    Args:
        point: (N, 2) points in the sole frame (origin at its center, x forward) [m].
        half: (2,) half length and half width [m].
    """
    u = (np.arange(_GRID) + 0.5) / _GRID * 2.0 - 1.0
    return _grid_mean_distance(np.ascontiguousarray(point, dtype=np.float64),
                               u * float(half[0]), u * float(half[1]))  # fmt: skip


@_jit
def _grid_mean_distance(point: _FloatArray, gx: _FloatArray, gy: _FloatArray) -> _FloatArray:
    out = np.empty(point.shape[0])
    for k in range(point.shape[0]):
        total = 0.0
        for i in range(gx.size):
            dx = point[k, 0] - gx[i]
            for j in range(gy.size):
                dy = point[k, 1] - gy[j]
                total += np.sqrt(dx * dx + dy * dy)
        out[k] = total / (gx.size * gy.size)
    return out


def yaw_friction_margin(
    com: _FloatArray,
    com_acc: _FloatArray,
    zmp: _FloatArray,
    angmom_rate_z: _FloatArray,
    sole: _FloatArray,
    sole_yaw: _FloatArray,
    half: _FloatArray,
    mass: float,
    gravity: float,
    friction: float,
) -> tuple[float, _FloatArray]:
    """The smallest margin over the samples, and the (N,) needed moments [N·m].

    Args:
        com: (N, 3) CoM [m].
        com_acc: (N, 3) its acceleration [m/s²].
        zmp: (N, 2) the ZMP, world [m].
        angmom_rate_z: (N,) the robot's L̇_z about its CoM [N·m].
        sole: (N, 2) the support sole's center, world [m].
        sole_yaw: (N,) its heading [rad].
        half: (2,) the sole's half length and half width [m].
        mass: robot mass [kg].
        gravity: g [m/s²].
        friction: the sole-floor friction coefficient μ.
    """
    arm = com[:, :2] - zmp
    needed = angmom_rate_z + mass * (arm[:, 0] * com_acc[:, 1] - arm[:, 1] * com_acc[:, 0])
    c, s = np.cos(sole_yaw), np.sin(sole_yaw)
    rel = zmp - sole
    local = np.column_stack([c * rel[:, 0] + s * rel[:, 1], -s * rel[:, 0] + c * rel[:, 1]])
    normal = mass * (gravity + com_acc[:, 2])
    capacity = friction * normal * mean_distance(local, half)
    ratio = np.abs(needed) / np.maximum(capacity, 1e-12)
    return float(1.0 - ratio.max()) if ratio.size else 1.0, needed
