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
    geom_xpos: NDArray[np.float64],
    geom_xmat: NDArray[np.float64],
    half: NDArray[np.float64],
    edges: bool = False,
) -> NDArray[np.float64]:
    """(M, 4, 2) floor projection of a box's bottom face, counter-clockwise seen from above.

    With ``edges`` (a walk that rolls its soles), a box on an edge (its bottom face's other
    end more than
    :data:`ezr.planning.foot_roll.EDGE_LIFT_M` above its lowest corner, as a sole rolled onto
    its toe or heel) is its part within that height of the lowest corner: each higher
    corner moved along its side of the face to that height.
    """
    from ezr.planning.foot_roll import EDGE_LIFT_M

    signs = np.array([[1.0, 1.0], [-1.0, 1.0], [-1.0, -1.0], [1.0, -1.0]])
    local = np.column_stack([signs * half[:2], np.full(4, -half[2])])  # (4, 3)
    rot = geom_xmat.reshape(-1, 3, 3)
    world = geom_xpos[:, None, :] + np.einsum("mij,kj->mki", rot, local)
    low = world[..., 2].min(axis=1, keepdims=True)
    height = world[..., 2] - low  # (M, 4) above the lowest corner
    if edges and np.any(height > EDGE_LIFT_M):
        # Corners 0-1 and 3-2 are the face's long sides (front and back along x).
        for a, b in ((0, 1), (1, 0), (3, 2), (2, 3)):
            ha, hb = height[:, a], height[:, b]
            cut = (ha > EDGE_LIFT_M) & (hb < ha)
            share = np.where(cut, (ha - EDGE_LIFT_M) / np.where(cut, ha - hb, 1.0), 0.0)
            share = np.clip(share, 0.0, 1.0)[:, None]
            world[:, a, :2] = np.where(
                cut[:, None],
                world[:, a, :2] + share * (world[:, b, :2] - world[:, a, :2]),
                world[:, a, :2],
            )
    return world[..., :2]
