"""The support polygon: sole boxes, their convex hull, and points kept inside it.

One implementation for the planner's checks (:func:`ezr.pipeline.support_margin`), the
simulator's measurements (:mod:`ezr.sim.geometry`) and the stabilizer's ZMP clamp
(:mod:`ezr.control.feedback_kernel`): the hull is Andrew's monotone chain, compiled with
numba so that the controller's 1 ms tick can call it.

Conventions: a sole is a level box of half length and half width ``half`` (2,) [m],
turned by its heading ``yaw`` [rad] (from +x toward +y) about the vertical; polygons are
counter-clockwise seen from above, world frame [m]. Support codes as in
:mod:`ezr.pattern`: 0 double, 1 left, 2 right; foot 0 is the left, 1 the right.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numpy.typing import ArrayLike, NDArray

from ezr.errors import EzrError
from ezr.pattern import SUPPORT_DOUBLE, SUPPORT_LEFT, SUPPORT_RIGHT

__all__ = [
    "MAX_VERTICES",
    "clamp",
    "clamp_to_feet",
    "convex_hull",
    "in_sole",
    "signed_distance_to_polygon",
    "sole_boxes",
    "support_polygons",
]

_FloatArray = NDArray[np.float64]
#: Most vertices a support polygon can have (the hull of two rectangles).
MAX_VERTICES = 8
#: The corners of a sole box in its own axes, counter-clockwise: (±1, ±1) half sizes.
_CORNER_SIGNS = ((-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0))
#: The measured support polygons drop corners this close to collinear [m²] (the
#: rounding of a foot's pose: two feet side by side have their toe corners in a line).
_COLLINEAR_M2 = 1e-15


# Helpers marked ``inline="always"`` are compiled into their callers, not on their own
# (each function of its own costs a cold start 0.1-0.2 s of numba's fixed work).
@numba.njit(cache=True, inline="always")
def _cross(o: _FloatArray, a: _FloatArray, b: _FloatArray) -> float:  # pragma: no cover
    """The z component of ``(a - o) × (b - o)`` of 2-D points: > 0 when o, a, b turn left."""
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])


@numba.njit(cache=True)
def in_sole(
    cx: float, cy: float, dx: float, dy: float, yaw: float, hx: float, hy: float
) -> tuple[float, float]:  # pragma: no cover - compiled
    """The point of a level sole box nearest ``(cx + dx, cy + dy)``.

    The box is centered at ``(cx, cy)``, of half length ``hx`` and half width ``hy``,
    turned by ``yaw`` about the vertical: the offset is clipped in the sole's axes.
    """
    c, s = math.cos(yaw), math.sin(yaw)
    u = min(max(c * dx + s * dy, -hx), hx)
    v = min(max(-s * dx + c * dy, -hy), hy)
    return cx + c * u - s * v, cy + s * u + c * v


@numba.njit(cache=True)
def _box_corners(
    cx: float, cy: float, yaw: float, half: _FloatArray, out: _FloatArray
) -> None:  # pragma: no cover - compiled
    """The (4, 2) corners of a level sole box into ``out``, counter-clockwise."""
    c, s = math.cos(yaw), math.sin(yaw)
    n = 0
    for sx, sy in _CORNER_SIGNS:
        out[n, 0] = cx + c * sx * half[0] - s * sy * half[1]
        out[n, 1] = cy + s * sx * half[0] + c * sy * half[1]
        n += 1


@numba.njit(cache=True)
def sole_boxes(
    centers: _FloatArray, yaw: _FloatArray, half: _FloatArray
) -> _FloatArray:  # pragma: no cover - compiled
    """(M, 4, 2) corners of M level sole boxes, counter-clockwise [m].

    Args:
        centers: (M, 2) the soles' centers, world [m].
        yaw: (M,) their headings [rad].
        half: (2,) half length and half width [m].
    """
    out = np.empty((centers.shape[0], 4, 2))
    for m in range(centers.shape[0]):
        _box_corners(centers[m, 0], centers[m, 1], yaw[m], half, out[m])
    return out


@numba.njit(cache=True, inline="always")
def _lexicographic_order(points: _FloatArray) -> NDArray[np.int64]:  # pragma: no cover
    """The indices of the (P, 2) points sorted by x, then y (a stable insertion sort)."""
    order = np.empty(points.shape[0], dtype=np.int64)
    for i in range(points.shape[0]):
        j = i
        while j > 0 and (points[order[j - 1], 0] > points[i, 0] or (
                points[order[j - 1], 0] == points[i, 0]
                and points[order[j - 1], 1] > points[i, 1])):  # fmt: skip
            order[j] = order[j - 1]
            j -= 1
        order[j] = i
    return order


@numba.njit(cache=True, inline="always")
def convex_hull(points: _FloatArray) -> tuple[NDArray[np.int64], int]:  # pragma: no cover
    """The convex hull of (P, 2) points, P >= 3: Andrew's monotone chain.

    Returns:
        A (2P,) buffer whose first ``m`` entries index the hull's vertices in
        ``points``, counter-clockwise from the lowest of the leftmost points (collinear
        points dropped), and ``m``.
    """
    order = _lexicographic_order(points)
    n = order.shape[0]
    hull = np.empty(2 * n, dtype=np.int64)
    m = 0
    for i in order:
        while m >= 2 and _cross(points[hull[m - 2]], points[hull[m - 1]], points[i]) <= 0.0:
            m -= 1
        hull[m] = i
        m += 1
    low = m + 1
    for r in range(n - 2, -1, -1):
        i = order[r]
        while m >= low and _cross(points[hull[m - 2]], points[hull[m - 1]], points[i]) <= 0.0:
            m -= 1
        hull[m] = i
        m += 1
    return hull, m - 1  # the last point repeats the first


@numba.njit(cache=True, inline="always")
def _inside(point: _FloatArray, hull: _FloatArray, m: int) -> bool:  # pragma: no cover
    """Whether ``point`` lies inside or on the counter-clockwise polygon ``hull[:m]``."""
    for i in range(m):
        a = hull[i]
        b = hull[(i + 1) % m]
        if (b[0] - a[0]) * (point[1] - a[1]) - (b[1] - a[1]) * (point[0] - a[0]) < 0.0:
            return False
    return True


@numba.njit(cache=True)
def _nearest_on_edges(
    point: _FloatArray, hull: _FloatArray, m: int, out: _FloatArray
) -> None:  # pragma: no cover - compiled
    """The point of the polygon ``hull[:m]``'s edges nearest ``point``, into ``out``."""
    best = math.inf
    for i in range(m):
        a = hull[i]
        b = hull[(i + 1) % m]
        abx, aby = b[0] - a[0], b[1] - a[1]
        s = ((point[0] - a[0]) * abx + (point[1] - a[1]) * aby) / max(abx * abx + aby * aby,
                                                                      1e-18)  # fmt: skip
        s = min(max(s, 0.0), 1.0)
        qx, qy = a[0] + s * abx, a[1] + s * aby
        d = math.hypot(point[0] - qx, point[1] - qy)
        if d < best:
            best = d
            out[0], out[1] = qx, qy


@numba.njit(cache=True)
def clamp(
    point: _FloatArray,
    centers: _FloatArray,
    half: _FloatArray,
    support: int,
    yaw: _FloatArray,
) -> _FloatArray:  # pragma: no cover - compiled
    """The point of the support feet's convex hull nearest ``point`` (itself inside).

    ``centers`` (2, >=2): the soles' centers (left, right), world [m]; ``support``: 0
    both feet, 1 the left, 2 the right; ``half`` the soles' half length and width,
    ``yaw`` (2,) their headings (level boxes turned about the vertical).
    """
    out = np.empty(2)
    if support != 0:
        f = 0 if support == 1 else 1
        out[0], out[1] = in_sole(centers[f, 0], centers[f, 1], point[0] - centers[f, 0],
                                 point[1] - centers[f, 1], yaw[f], half[0], half[1])  # fmt: skip
        return out
    corners = np.empty((8, 2))
    for f in range(2):
        _box_corners(centers[f, 0], centers[f, 1], yaw[f], half, corners[4 * f : 4 * f + 4])
    index, m = convex_hull(corners)
    hull = corners[index[:m]]
    if _inside(point, hull, m):
        out[0], out[1] = point[0], point[1]
        return out
    _nearest_on_edges(point, hull, m, out)
    return out


def clamp_to_feet(
    point: _FloatArray,
    centers: _FloatArray,
    half: _FloatArray,
    feet: tuple[int, ...],
    yaw: _FloatArray | None = None,
) -> _FloatArray:
    """The point of the feet's convex hull nearest ``point`` (itself when inside).

    Args:
        point: (2,) a point, world [m].
        centers: (2, 2) sole centers (left, right), world [m].
        half: (2,) half length and half width of the (level) soles, already shrunk by
            any margin [m].
        feet: the feet that support (indices 0 left, 1 right; one or two).
        yaw: (2,) the soles' headings, from +x toward +y [rad]; forward (0) when omitted.

    The compiled :func:`clamp`.
    """
    support = 0 if len(feet) == 2 else 1 if feet[0] == 0 else 2
    heading = np.zeros(2) if yaw is None else np.asarray(yaw, dtype=float)
    return clamp(np.asarray(point, dtype=float), np.asarray(centers, dtype=float),
                 np.asarray(half, dtype=float), support, heading)  # fmt: skip


@numba.njit(cache=True, inline="always")
def _drop_nearly_collinear(
    points: _FloatArray, vertices: NDArray[np.int64], m: int
) -> int:  # pragma: no cover - compiled
    """Drop the polygon ``points[vertices[:m]]``'s vertices that hardly turn.

    A vertex whose turn (the cross product of its two edges) is at most
    :data:`_COLLINEAR_M2` is dropped; returns the new count (``vertices`` is shortened
    in place).
    """
    k = 0
    while m > 3 and k < m:
        turn = _cross(points[vertices[(k - 1) % m]], points[vertices[k]],
                      points[vertices[(k + 1) % m]])  # fmt: skip
        if turn > _COLLINEAR_M2:
            k += 1
            continue
        for j in range(k, m - 1):
            vertices[j] = vertices[j + 1]
        m -= 1
        k = 0
    return m


@numba.njit(cache=True, inline="always")
def _all_inside(
    points: _FloatArray, vertices: NDArray[np.int64], m: int
) -> bool:  # pragma: no cover - compiled
    """Whether every point lies inside or on the polygon ``points[vertices[:m]]``.

    Within 1e-12 m² of cross product: a corner on an edge counts as on it.
    """
    for k in range(m):
        a = points[vertices[k]]
        b = points[vertices[(k + 1) % m]]
        e0, e1 = b[0] - a[0], b[1] - a[1]
        for p in range(points.shape[0]):
            if not e0 * (points[p, 1] - a[1]) - e1 * (points[p, 0] - a[0]) >= -1e-12:
                return False
    return True


@numba.njit(cache=True)
def _double_support_hulls(
    corners: _FloatArray, double: NDArray[np.int64], poly: _FloatArray
) -> None:  # pragma: no cover - compiled
    """The hull of the (M, 8, 2) ``corners`` of each sample in ``double``, into ``poly``.

    The feet hardly move in a double support, so the hull's vertices are the same
    corners from sample to sample: they are taken from the previous sample when all
    eight corners are still inside or on that polygon (which keeps a corner that has
    come onto an edge), else found again.
    """
    vertices = np.zeros(2 * corners.shape[1], dtype=np.int64)
    m = 0
    for i in double:
        pts = corners[i]
        if m == 0 or not _all_inside(pts, vertices, m):
            vertices, m = convex_hull(pts)
            m = _drop_nearly_collinear(pts, vertices, m)
        for k in range(m):  # by coordinate: a row assigned compiles numba's error message
            poly[i, k, 0] = pts[vertices[k], 0]
            poly[i, k, 1] = pts[vertices[k], 1]


def support_polygons(
    support: NDArray[np.int64], left: NDArray[np.float64], right: NDArray[np.float64]
) -> NDArray[np.float64]:
    """(M, 8, 2) NaN-padded support polygons from the (M, 4, 2) foot rectangles.

    The support foot's rectangle in single support, the convex hull of both in double
    support (``support`` codes of :mod:`ezr.pattern`); counter-clockwise.
    """
    m = support.shape[0]
    poly = np.full((m, MAX_VERTICES, 2), np.nan)
    is_left = support == SUPPORT_LEFT
    is_right = support == SUPPORT_RIGHT
    poly[is_left, :4] = left[is_left]
    poly[is_right, :4] = right[is_right]
    double = np.flatnonzero(support == SUPPORT_DOUBLE).astype(np.int64)
    corners = np.ascontiguousarray(np.concatenate([left, right], axis=1), dtype=float)
    _double_support_hulls(corners, double, poly)
    return poly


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
