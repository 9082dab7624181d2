"""Support polygons, signed distances to them, and frames of the measured bodies."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ezr.errors import EzrError
from ezr.pattern import SUPPORT_DOUBLE, SUPPORT_LEFT, SUPPORT_RIGHT

__all__ = ["signed_distance_to_polygon", "support_polygons"]

#: Most vertices a support polygon can have (the hull of two rectangles).
_MAX_VERTICES = 8


def _convex_hull(points: NDArray[np.float64]) -> NDArray[np.float64]:
    """Counter-clockwise convex hull of 2-D points (scipy's Qhull), collinear points dropped."""
    return np.asarray(points[_hull_vertices(points)], dtype=float)


def signed_distance_to_polygon(point: ArrayLike, polygon: ArrayLike) -> NDArray[np.float64]:
    """Signed distance of points to convex polygons, positive inside [m].

    Args:
        point: (..., 2) points.
        polygon: (..., K, 2) convex polygons, counter-clockwise; rows may be padded with
            NaN (or repeat a vertex) after the last vertex.

    Returns:
        (...,) distance to the nearest edge, positive inside, negative outside; NaN
        where the point is NaN or the polygon has fewer than 3 vertices.
    """
    p = np.asarray(point, dtype=float)
    poly = np.asarray(polygon, dtype=float)
    if p.shape[-1] != 2 or poly.shape[-1] != 2 or poly.shape[:-2] != p.shape[:-1]:
        raise EzrError(f"point {p.shape} and polygon {poly.shape}: expected (..., 2), (..., K, 2)")
    valid = np.isfinite(poly).all(axis=-1)
    count = valid.sum(axis=-1)
    # Pad with the last valid vertex so padded edges have zero length.
    last = np.take_along_axis(poly, np.maximum(count - 1, 0)[..., None, None], axis=-2)
    poly = np.where(valid[..., None], poly, last)
    nxt = np.roll(poly, -1, axis=-2)
    # The closing edge goes from the last valid vertex to the first one.
    edge = nxt - poly
    length = np.linalg.norm(edge, axis=-1)
    rel = p[..., None, :] - poly
    cross = edge[..., 0] * rel[..., 1] - edge[..., 1] * rel[..., 0]
    degenerate = length < 1e-12
    with np.errstate(invalid="ignore", divide="ignore"):
        line = np.where(degenerate, np.inf, cross / np.where(degenerate, 1.0, length))
        s = np.clip(np.sum(rel * edge, axis=-1) / np.where(degenerate, 1.0, length**2), 0.0, 1.0)
    closest = poly + s[..., None] * edge
    seg = np.linalg.norm(p[..., None, :] - closest, axis=-1)
    inside = np.all(np.where(degenerate, True, cross >= 0.0), axis=-1)
    dist = np.where(inside, np.min(line, axis=-1), -np.min(seg, axis=-1))
    bad = (count < 3) | ~np.isfinite(p).all(axis=-1)
    return np.where(bad, np.nan, dist)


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
    # The feet hardly move in a double support, so the hull's vertices are the same
    # corners from sample to sample: take them from the previous sample when all eight
    # corners are still inside or on that polygon, else ask Qhull again.
    vertices: NDArray[np.intp] | None = None
    for i in double:
        pts = corners[i]
        if vertices is None or not _all_inside(pts, pts[vertices]):
            vertices = _hull_vertices(pts)
        poly[i, : len(vertices)] = pts[vertices]
    return poly


def _hull_vertices(points: NDArray[np.float64]) -> NDArray[np.intp]:
    """Indices of the counter-clockwise convex hull of 2-D points (scipy's Qhull)."""
    from scipy.spatial import ConvexHull

    return np.asarray(ConvexHull(points).vertices, dtype=np.intp)


def _all_inside(points: NDArray[np.float64], polygon: NDArray[np.float64]) -> bool:
    """Whether every point lies inside or on a counter-clockwise convex polygon."""
    edge = np.roll(polygon, -1, axis=0) - polygon  # (K, 2)
    rel = points[None, :, :] - polygon[:, None, :]  # (K, P, 2)
    cross = edge[:, None, 0] * rel[..., 1] - edge[:, None, 1] * rel[..., 0]
    return bool(np.all(cross >= -1e-12))
