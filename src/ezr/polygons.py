"""Convex polygons on the floor: hulls, signed distances, nearest points.

Shared by the simulation's measurements (:mod:`ezr.sim.geometry`) and the controller
(:mod:`ezr.control.dcm`), which keeps its corrected ZMP inside the support polygon.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ezr.errors import EzrError

__all__ = ["hull_vertices", "nearest_point_in_polygon", "signed_distance_to_polygon"]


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
    p, poly = _points_and_polygons(point, polygon)
    count, line, _, seg, inside = _edges(p, poly)
    dist = np.where(inside, np.min(line, axis=-1), -np.min(seg, axis=-1))
    bad = (count < 3) | ~np.isfinite(p).all(axis=-1)
    return np.where(bad, np.nan, dist)


def nearest_point_in_polygon(point: ArrayLike, polygon: ArrayLike) -> NDArray[np.float64]:
    """The points of convex polygons nearest to points: the point itself when inside.

    Args:
        point: (..., 2) points.
        polygon: (..., K, 2) convex polygons, as for :func:`signed_distance_to_polygon`.

    Returns:
        (..., 2) the nearest points [m].
    """
    p, poly = _points_and_polygons(point, polygon)
    _, _, closest, seg, inside = _edges(p, poly)
    nearest = np.take_along_axis(closest, np.argmin(seg, axis=-1)[..., None, None], axis=-2)
    return np.where(inside[..., None], p, nearest[..., 0, :])


def hull_vertices(
    points: NDArray[np.float64], previous: NDArray[np.intp] | None = None
) -> NDArray[np.intp]:
    """Indices of the counter-clockwise convex hull of 2-D points, reusing ``previous``.

    For points that hardly move between calls (two feet in a double support): the
    previous hull's indices are kept while every point is still inside or on that
    polygon, else Qhull is asked again.
    """
    if previous is None or not _all_inside(points, points[previous]):
        return _hull_vertices(points)
    return previous


def _points_and_polygons(
    point: ArrayLike, polygon: ArrayLike
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    p = np.asarray(point, dtype=float)
    poly = np.asarray(polygon, dtype=float)
    if p.shape[-1] != 2 or poly.shape[-1] != 2 or poly.shape[:-2] != p.shape[:-1]:
        raise EzrError(f"point {p.shape} and polygon {poly.shape}: expected (..., 2), (..., K, 2)")
    return p, poly


def _edges(p: NDArray[np.float64], poly: NDArray[np.float64]) -> tuple[NDArray[np.float64], ...]:
    """The polygons' edges seen from the points.

    Returns the vertex count, per edge the signed distance to its line, its nearest
    point and the distance to that, and whether each point is inside.
    """
    valid = np.asarray(np.isfinite(poly).all(axis=-1))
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
    return count, line, closest, seg, inside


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
