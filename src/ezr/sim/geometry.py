"""Support polygons, signed distances to them, and frames of the measured bodies."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ezr.pattern import SUPPORT_DOUBLE, SUPPORT_LEFT, SUPPORT_RIGHT
from ezr.polygons import hull_vertices, signed_distance_to_polygon

__all__ = ["signed_distance_to_polygon", "support_polygons"]

#: Most vertices a support polygon can have (the hull of two rectangles).
_MAX_VERTICES = 8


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


def support_polygons(
    support: NDArray[np.int64], left: NDArray[np.float64], right: NDArray[np.float64]
) -> NDArray[np.float64]:
    """(M, 8, 2) NaN-padded support polygons from the (M, 4, 2) foot rectangles.

    The support foot's rectangle in single support, the convex hull of both in double
    support (``support`` codes of :mod:`ezr.pattern`); counter-clockwise.
    """
    m = support.shape[0]
    poly = np.full((m, _MAX_VERTICES, 2), np.nan)
    is_left = support == SUPPORT_LEFT
    is_right = support == SUPPORT_RIGHT
    poly[is_left, :4] = left[is_left]
    poly[is_right, :4] = right[is_right]
    double = np.flatnonzero(support == SUPPORT_DOUBLE)
    corners = np.concatenate([left, right], axis=1)  # (M, 8, 2)
    # The feet hardly move in a double support: the hull's corners carry over.
    vertices: NDArray[np.intp] | None = None
    for i in double:
        pts = corners[i]
        vertices = hull_vertices(pts, vertices)
        poly[i, : len(vertices)] = pts[vertices]
    return poly
