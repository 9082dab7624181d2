"""Frames of the measured bodies and the floor projection of their feet.

The support polygons and the signed distance to them are
:mod:`ezr.planning.support_polygon`'s (re-exported here), one hull for the planner's
checks, the simulator's measurements and the stabilizer.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ezr.planning.support_polygon import signed_distance_to_polygon, support_polygons

__all__ = ["signed_distance_to_polygon", "support_polygons"]


def _roll_pitch_yaw(
    xmat: NDArray[np.float64],
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Roll, pitch and yaw (Z-Y-X Euler) of (M, 9) row-major rotation matrices [rad].

    ``R = Rz(yaw) Ry(pitch) Rx(roll)``: positive roll leans the torso towards -y
    (right), positive pitch towards +x (forward).
    """
    r10, r00 = xmat[:, 3], xmat[:, 0]
    r20, r21, r22 = xmat[:, 6], xmat[:, 7], xmat[:, 8]
    return np.arctan2(r21, r22), np.arctan2(-r20, np.hypot(r21, r22)), np.arctan2(r10, r00)


def _to_frame(
    p: NDArray[np.float64], origin: NDArray[np.float64], xmat: NDArray[np.float64]
) -> NDArray[np.float64]:
    """(M, 3) points ``p`` in frames with (M, 3) origins and (M, 9) row-major axes."""
    rot = xmat.reshape(-1, 3, 3)
    return np.einsum("mji,mj->mi", rot, p - origin)


def _foot_corners(
    geom_xpos: NDArray[np.float64], geom_xmat: NDArray[np.float64], half: NDArray[np.float64]
) -> NDArray[np.float64]:
    """(M, 4, 2) floor projection of a box's bottom face, counter-clockwise seen from above."""
    signs = np.array([[1.0, 1.0], [-1.0, 1.0], [-1.0, -1.0], [1.0, -1.0]])
    local = np.column_stack([signs * half[:2], np.full(4, -half[2])])  # (4, 3)
    rot = geom_xmat.reshape(-1, 3, 3)
    world = geom_xpos[:, None, :] + np.einsum("mij,kj->mki", rot, local)
    return world[..., :2]
