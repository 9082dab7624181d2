"""A footstep plan checked against a robot's step limits, its soles and the control period.

Each landing is measured in the frame of its support sole (the other foot's last
footstep): its forward or backward distance, its lateral distance toward its own side,
its yaw change, and the least distance between the two soles' rectangles, at the
landing and along the swing sole's path (a straight line from lift-off to landing, the
yaw interpolated). The standing start is measured the same way (the right sole against
the left); the final stance is the last landing against its support.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from ezr.errors import ConfigError
from ezr.limits import MAX_SAMPLES, MAX_SINGLE_SUPPORT_OMEGA_T, MIN_PHASE_SAMPLES
from ezr.params import Config, GaitParams, RobotParams, StepLimits
from ezr.planning.footstep_list import Footstep, FootstepPlan

__all__ = [
    "check_plan",
    "check_timing",
    "landing_problem",
    "relative_pose",
    "sole_corners",
    "sole_distance",
]

#: Slack on every limit, so that a step generated exactly at a limit passes [m, deg].
LIMIT_SLACK = 1e-9
#: Largest spacing of the swing path's samples: position [m] and yaw [deg].
PATH_STEP_M = 0.005
PATH_STEP_DEG = 1.0
MAX_PATH_SAMPLES = 400


def relative_pose(support: Footstep, landing: Footstep) -> tuple[float, float, float]:
    """The landing in the support sole's frame: forward [m], left [m], yaw change [deg]."""
    c, s = math.cos(support.yaw_rad), math.sin(support.yaw_rad)
    dx, dy = landing.x_m - support.x_m, landing.y_m - support.y_m
    return c * dx + s * dy, -s * dx + c * dy, landing.yaw_deg - support.yaw_deg


def sole_corners(poses: NDArray[np.float64], length: float, width: float) -> NDArray[np.float64]:
    """The corners of sole rectangles, counter-clockwise.

    Args:
        poses: (..., 3) sole centers' x [m], y [m] and yaw [rad].
        length: sole length along its x axis [m].
        width: sole width along its y axis [m].

    Returns:
        (..., 4, 2) corners, world frame [m].
    """
    poses = np.asarray(poses, dtype=float)
    local = 0.5 * np.array([[length, width], [-length, width], [-length, -width], [length, -width]])
    c, s = np.cos(poses[..., 2]), np.sin(poses[..., 2])
    rot = np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2)  # (..., 2, 2)
    return poses[..., None, :2] + np.einsum("...ij,kj->...ki", rot, local)


def _segment_distance(
    points: NDArray[np.float64], poly: NDArray[np.float64]
) -> NDArray[np.float64]:
    """(...,) least distance from points (..., P, 2) to the edges of polygons (..., V, 2)."""
    a, b = poly, np.roll(poly, -1, axis=-2)
    d = b - a
    rel = points[..., :, None, :] - a[..., None, :, :]
    t = np.clip(np.sum(rel * d[..., None, :, :], -1) / np.sum(d * d, -1)[..., None, :], 0.0, 1.0)
    gap = rel - t[..., None] * d[..., None, :, :]
    return np.sqrt(np.sum(gap * gap, -1)).min(axis=(-2, -1))


def _overlap(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.bool_]:
    """(...,) whether convex polygons (..., V, 2) intersect: no edge normal separates them."""
    edges = np.concatenate([np.roll(a, -1, -2) - a, np.roll(b, -1, -2) - b], axis=-2)
    normals = np.stack([-edges[..., 1], edges[..., 0]], axis=-1)  # (..., 2V, 2)
    pa = np.einsum("...vk,...nk->...vn", a, normals)
    pb = np.einsum("...vk,...nk->...vn", b, normals)
    separated = (pa.max(-2) < pb.min(-2)) | (pb.max(-2) < pa.min(-2))
    return np.asarray(~separated.any(-1))


def sole_distance(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    """Least distance between convex polygons, 0 where they overlap.

    Args:
        a: (..., V, 2) polygons' corners, in order [m].
        b: (..., W, 2) polygons' corners, broadcast against ``a`` [m].

    Returns:
        (...,) the distances [m].
    """
    a, b = np.broadcast_arrays(np.asarray(a, float), np.asarray(b, float))
    apart = np.minimum(_segment_distance(a, b), _segment_distance(b, a))
    return np.where(_overlap(a, b), 0.0, apart)


def _apart_by_more(
    poses: NDArray[np.float64], support: Footstep, size: tuple[float, float], threshold: float
) -> bool:
    """Whether soles at ``poses`` (K, 3) are all surely more than ``threshold`` from the support's.

    A lower bound of two equal rectangles' distance: their separation along each one's
    axes (the other's half extents projected on them; the largest of the four is the
    distance where a corner is nearest an edge), less :data:`_BOUND_MARGIN`.
    """
    length, width = size
    c, s = math.cos(support.yaw_rad), math.sin(support.yaw_rad)
    dx, dy = poses[:, 0] - support.x_m, poses[:, 1] - support.y_m
    along, across = c * dx + s * dy, -s * dx + c * dy  # in the support sole's frame
    turn = poses[:, 2] - support.yaw_rad
    cos_t, sin_t = np.cos(turn), np.sin(turn)
    half_x = (length * np.abs(cos_t) + width * np.abs(sin_t) + length) / 2
    half_y = (length * np.abs(sin_t) + width * np.abs(cos_t) + width) / 2
    apart = np.max([np.abs(along) - half_x, np.abs(across) - half_y,
                    np.abs(cos_t * along + sin_t * across) - half_x,
                    np.abs(cos_t * across - sin_t * along) - half_y], axis=0)  # fmt: skip
    return bool(np.all(apart > threshold + _BOUND_MARGIN))


#: What :func:`_apart_by_more` keeps below its bound: far more than the distances'
#: rounding, so that it clears only what the exact distance clears [m].
_BOUND_MARGIN = 1e-9


def _path_poses(liftoff: Footstep, landing: Footstep) -> NDArray[np.float64]:
    """(K, 3) the swing sole's poses from lift-off to landing: a line, the yaw linear."""
    length = math.hypot(landing.x_m - liftoff.x_m, landing.y_m - liftoff.y_m)
    turn = abs(landing.yaw_deg - liftoff.yaw_deg)
    k = math.ceil(max(length / PATH_STEP_M, turn / PATH_STEP_DEG)) + 1
    s = np.linspace(0.0, 1.0, int(min(max(k, 2), MAX_PATH_SAMPLES)))[:, None]
    return (1.0 - s) * liftoff.pose + s * landing.pose


def landing_problem(
    support: Footstep,
    liftoff: Footstep | None,
    landing: Footstep,
    robot: RobotParams,
    limits: StepLimits,
    what: str = "the landing",
) -> str | None:
    """What the landing breaks of the step limits, or None (``liftoff`` None: no swing).

    ``what`` names the landing in the message.

    Returns:
        e.g. ``"step length 0.250 m exceeds max_length_m=0.2 (...)"``: the quantity, its
        value and the limit, with ``{support}`` and ``{liftoff}`` in place of the
        footsteps it is measured from.
    """
    forward, left, turn = relative_pose(support, landing)
    side = 1.0 if landing.foot == "left" else -1.0
    lateral, eps = side * left, LIMIT_SLACK
    if abs(forward) > limits.max_length_m + eps:
        where = "ahead of" if forward > 0 else "behind"
        return (
            f"step length {abs(forward):.3f} m exceeds max_length_m={limits.max_length_m} "
            f"({what} {where} the support sole, {{support}})"
        )
    if not limits.min_width_m - eps <= lateral <= limits.max_width_m + eps:
        narrow = lateral < limits.min_width_m
        bound = "is below min_width_m" if narrow else "exceeds max_width_m"
        value = limits.min_width_m if narrow else limits.max_width_m
        return (
            f"step width {lateral:.3f} m {bound}={value} ({what}'s distance to the "
            f"{landing.foot} of the support sole, {{support}})"
        )
    if abs(turn) > limits.max_yaw_deg + eps:
        return (
            f"yaw change {turn:.1f}° exceeds max_yaw_deg={limits.max_yaw_deg} ({what} "
            "relative to the support sole, {support})"
        )
    if liftoff is not None and abs(landing.yaw_deg - liftoff.yaw_deg) > limits.max_yaw_deg + eps:
        return (
            f"yaw change {landing.yaw_deg - liftoff.yaw_deg:.1f}° exceeds max_yaw_deg="
            f"{limits.max_yaw_deg} (the swing foot from lift-off, {{liftoff}}, to landing)"
        )
    return _gap_problem(support, liftoff, landing, robot, limits, what)


def _gap_problem(
    support: Footstep,
    liftoff: Footstep | None,
    landing: Footstep,
    robot: RobotParams,
    limits: StepLimits,
    what: str,
) -> str | None:
    """The soles' clearance at the landing and along the swing path, or None."""
    size = (robot.foot_length_m, robot.foot_width_m)
    path = None if liftoff is None else _path_poses(liftoff, landing)
    poses = np.asarray(landing.pose, dtype=float)[None] if path is None else path
    if _apart_by_more(poses, support, size, limits.min_gap_m - LIMIT_SLACK):
        return None  # the steps of a walk: the polygons' distances are not needed
    fixed = sole_corners(support.pose, *size)
    gap = float(sole_distance(sole_corners(landing.pose, *size), fixed))
    if gap < limits.min_gap_m - LIMIT_SLACK:
        apart = "overlap" if gap == 0.0 else f"are {gap:.3f} m apart"
        return (
            f"the soles {apart}, closer than min_gap_m={limits.min_gap_m} ({what} and "
            "the support sole, {support})"
        )
    if path is None:
        return None
    gaps = sole_distance(sole_corners(path, *size), fixed[None])
    worst = int(np.argmin(gaps))
    if gaps[worst] < limits.min_gap_m - LIMIT_SLACK:
        share = 100.0 * worst / max(len(path) - 1, 1)
        return (
            f"the swing sole passes {gaps[worst]:.3f} m from the support sole ({{support}}), "
            f"closer than min_gap_m={limits.min_gap_m} (at {share:.0f} % of its straight path "
            "from lift-off, {liftoff})"
        )
    return None


def _name(plan: FootstepPlan, i: int) -> str:
    return f"footstep {i + 1} ({plan.rows[i].foot})"


def check_plan(
    plan: FootstepPlan, robot: RobotParams, gait: GaitParams, limits: StepLimits
) -> None:
    """Check every step of a plan against the robot's step limits and soles.

    The standing start (the right sole against the left), every landing against its
    support sole and along its swing path, and each footstep's single support against
    the swing foot's rise and descent (at least ``2 * gait.swing_rise_s``).

    Raises:
        ConfigError: at the first violation, naming the footstep (1-based, as in the
            list), the quantity, its value and the limit.
    """
    left, right = plan.start
    problem = landing_problem(left, None, right, robot, limits, "the standing right sole")
    if problem is not None:
        raise ConfigError(f"{_name(plan, 1)}: {problem.format(support='footstep 1')}")
    for support, liftoff, i in plan.swings():
        problem = landing_problem(plan.rows[support], plan.rows[liftoff], plan.rows[i], robot,
                                  limits)  # fmt: skip
        if problem is not None:
            text = problem.format(
                support=f"footstep {support + 1}", liftoff=f"footstep {liftoff + 1}"
            )
            raise ConfigError(f"{_name(plan, i)}: {text}")
        single = plan.rows[i].single_support_s
        if single is not None and single < 2 * gait.swing_rise_s - 1e-12:
            raise ConfigError(
                f"{_name(plan, i)}: single_support_s={single} is too short for the swing "
                f"foot's rise and descent: valid is at least 2 * swing_rise_s = "
                f"{2 * gait.swing_rise_s:g}"
            )


def check_timing(plan: FootstepPlan, config: Config) -> None:
    """Check a plan's own durations against the control period, and its length in samples.

    Each duration a footstep sets must be a whole number of control periods, at least
    :data:`~ezr.limits.MIN_PHASE_SAMPLES` of them, and a single support no longer than
    the pendulum allows (as ``[gait]``'s own, in :class:`~ezr.params.Config`); the walk
    at most :data:`~ezr.limits.MAX_SAMPLES` samples.

    Raises:
        ConfigError: naming the footstep, the duration and what is valid.
    """
    dt, g = config.planner.dt_s, config.planner.gravity_mps2
    longest = MAX_SINGLE_SUPPORT_OMEGA_T * math.sqrt(config.robot.com_height_m / g)
    for i, row in enumerate(plan.rows[2:], start=2):
        for name in ("single_support_s", "double_support_s"):
            value = getattr(row, name)
            if value is None:
                continue
            ratio = value / dt
            if abs(ratio - round(ratio)) > 1e-6:
                raise ConfigError(
                    f"{_name(plan, i)}: {name}={value} is not a whole number of control "
                    f"periods dt_s={dt}"
                )
            if round(ratio) < MIN_PHASE_SAMPLES:
                raise ConfigError(
                    f"{_name(plan, i)}: {name}={value} is too short: a phase needs at least "
                    f"{MIN_PHASE_SAMPLES} control periods, {MIN_PHASE_SAMPLES * dt:g} s at "
                    f"dt_s={dt}"
                )
        if row.single_support_s is not None and row.single_support_s > longest:
            raise ConfigError(
                f"{_name(plan, i)}: single_support_s={row.single_support_s} is too long for "
                f"the pendulum: valid is at most {longest:.3g} s at com_height_m="
                f"{config.robot.com_height_m:.4g}"
            )
    samples = plan.total_samples(config.gait, dt)
    if samples > MAX_SAMPLES:
        raise ConfigError(
            f"the walk would have {samples} samples ({plan.steps} steps at dt_s={dt}): at most "
            f"{MAX_SAMPLES} are allowed; take fewer steps or shorter phases, or raise dt_s"
        )
