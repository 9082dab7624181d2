"""Footstep plans from a velocity command: an omnidirectional unicycle, step by step.

The feet's midpoint is a pelvis pose (x, y, heading) driven by the command (forward
speed ``vx``, leftward ``vy``, both in the heading frame, and turning rate ``wz``),
integrated exactly over each step's period (single and double support). At the end of
step k's period, its swing foot lands half a step width to its side of the pelvis pose,
heading with it, clipped to the step limits in the support sole's frame; a clipped
landing moves the pelvis pose to the one it belongs to, so the walk falls behind the
command rather than running ahead of the feet. A last step closes the feet side by
side. A start stance and support foot other than the origin's let a later replan
continue from the robot's current footsteps.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

import numpy as np

from ezr.errors import ConfigError
from ezr.params import GaitParams, RobotParams, StepLimits
from ezr.planning.footstep_check import landing_problem, relative_pose
from ezr.planning.footstep_list import Footstep, FootstepPlan, other_foot
from ezr.planning.footstep_walks import Pose, foot_at, legs_needed, stance

__all__ = ["Segment", "from_schedule", "from_velocity"]

#: One piece of a command: vx [m/s], vy [m/s], wz [rad/s], duration [s].
Segment = tuple[float, float, float, float]
#: Largest speed [m/s] and turning rate [rad/s] a command may ask (the steps are clipped
#: to the limits long before).
MAX_SPEED_MPS = 10.0
MAX_TURN_RADPS = 10.0
#: Halvings of the search for the largest share of a clipped landing that clears the
#: support sole.
GAP_SEARCH_STEPS = 12


def _checked(segments: Sequence[Segment]) -> list[Segment]:
    out = []
    names = ("vx_mps", "vy_mps", "wz_radps", "duration_s")
    bounds = (MAX_SPEED_MPS, MAX_SPEED_MPS, MAX_TURN_RADPS, math.inf)
    for i, segment in enumerate(segments):
        if len(segment) != 4:
            raise ConfigError(
                f"command segment {i + 1}={segment!r:.60} must be (vx_mps, vy_mps, "
                "wz_radps, duration_s)"
            )
        for name, value, bound in zip(names, segment, bounds, strict=True):
            ok = isinstance(value, int | float) and not isinstance(value, bool)
            if not ok or not math.isfinite(value) or abs(value) > bound:
                raise ConfigError(
                    f"command segment {i + 1}: {name}={value!r} must be a finite number"
                    + ("" if math.isinf(bound) else f" in [{-bound:g}, {bound:g}]")
                )
        if segment[3] <= 0.0:
            raise ConfigError(f"command segment {i + 1}: duration_s={segment[3]!r} must be > 0")
        out.append(tuple(float(v) for v in segment))
    if not out:
        raise ConfigError("a velocity command needs at least one segment (vx, vy, wz, duration)")
    return out  # type: ignore[return-value]


def _advance(pose: Pose, vx: float, vy: float, wz: float, dt: float) -> Pose:
    """The unicycle's pose after ``dt`` [s] of a constant body-frame command."""
    x, y, heading = pose
    turn = wz * dt
    if abs(turn) < 1e-12:
        fx, fy = vx * dt, vy * dt
    else:
        s, c = math.sin(turn), 1.0 - math.cos(turn)
        fx, fy = (s * vx - c * vy) / wz, (c * vx + s * vy) / wz
    cos, sin = math.cos(heading), math.sin(heading)
    return x + cos * fx - sin * fy, y + sin * fx + cos * fy, heading + turn


def _integrate(pose: Pose, segments: Sequence[Segment], t0: float, t1: float) -> Pose:
    """The pose after the command's window ``[t0, t1]`` [s], segment by segment."""
    start = 0.0
    for vx, vy, wz, duration in segments:
        lo, hi = max(t0, start), min(t1, start + duration)
        if hi > lo:
            pose = _advance(pose, vx, vy, wz, hi - lo)
        start += duration
    return pose


def _place(support: Footstep, foot: str, forward: float, lateral: float, yaw: float) -> Footstep:
    """The footstep ``forward`` and ``lateral`` (toward its side) of the support sole [m]."""
    side = 1.0 if foot == "left" else -1.0
    c, s = math.cos(support.yaw_rad), math.sin(support.yaw_rad)
    dy = side * lateral
    return Footstep(
        "left" if foot == "left" else "right",
        support.x_m + c * forward - s * dy,
        support.y_m + s * forward + c * dy,
        yaw,
    )


def _clip(
    support: Footstep,
    liftoff: Footstep,
    target: Footstep,
    limits: StepLimits,
    width: float,
    robot: RobotParams | None,
) -> Footstep:
    """``target`` clipped to the step limits; with ``robot``, also to the soles' gap.

    A landing that still comes too close to the support sole (at touch-down or along
    its swing) is pulled toward the stance beside the support sole by the least share
    that clears it.
    """
    forward, left, turn = relative_pose(support, target)
    side = 1.0 if target.foot == "left" else -1.0
    forward = float(np.clip(forward, -limits.max_length_m, limits.max_length_m))
    lateral = float(np.clip(side * left, limits.min_width_m, limits.max_width_m))
    yaw = support.yaw_deg + float(np.clip(turn, -limits.max_yaw_deg, limits.max_yaw_deg))
    yaw = float(
        np.clip(yaw, liftoff.yaw_deg - limits.max_yaw_deg, liftoff.yaw_deg + limits.max_yaw_deg)
    )
    landing = _place(support, target.foot, forward, lateral, yaw)
    if robot is None or landing_problem(support, liftoff, landing, robot, limits) is None:
        return landing
    home = float(np.clip(width, limits.min_width_m, limits.max_width_m))
    lo, hi = 0.0, 1.0  # share of the clipped landing kept: lo clears the gap (or is 0)
    for _ in range(GAP_SEARCH_STEPS):
        mid = (lo + hi) / 2
        trial = _place(support, target.foot, mid * forward, home + mid * (lateral - home),
                       support.yaw_deg + mid * (yaw - support.yaw_deg))  # fmt: skip
        if landing_problem(support, liftoff, trial, robot, limits) is None:
            lo = mid
        else:
            hi = mid
    return _place(support, target.foot, lo * forward, home + lo * (lateral - home),
                  support.yaw_deg + lo * (yaw - support.yaw_deg))  # fmt: skip


def _pelvis_of(landing: Footstep, width: float) -> Pose:
    """The midpoint pose ``landing`` lies half of ``width`` to the side of."""
    half = width / 2 if landing.foot == "left" else -width / 2
    heading = landing.yaw_rad
    return landing.x_m + half * math.sin(heading), landing.y_m - half * math.cos(heading), heading


def _start(gait: GaitParams, start: tuple[Footstep, Footstep] | None) -> tuple[Footstep, Footstep]:
    if start is None:
        return stance((0.0, 0.0, 0.0), gait.step_width_m)
    if len(start) != 2 or not all(isinstance(f, Footstep) for f in start):
        raise ConfigError(f"start={start!r:.80} must be two Footsteps, the left then the right")
    if (start[0].foot, start[1].foot) != ("left", "right"):
        raise ConfigError(
            f"start has feet ({start[0].foot}, {start[1].foot}): give the left sole, then the right"
        )
    untimed = dataclasses.replace
    return (
        untimed(start[0], single_support_s=None, double_support_s=None),
        untimed(start[1], single_support_s=None, double_support_s=None),
    )


def from_schedule(
    gait: GaitParams,
    limits: StepLimits,
    segments: Sequence[Segment],
    *,
    start: tuple[Footstep, Footstep] | None = None,
    first_support: str | None = None,
    robot: RobotParams | None = None,
    landed: str | None = None,
) -> FootstepPlan:
    """The footsteps of a piecewise-constant velocity command (module docstring).

    Args:
        gait: the step period (``single_support_s + double_support_s``), the step width
            and, by default, the first support foot.
        limits: each landing is clipped to them.
        segments: ``(vx_mps, vy_mps, wz_radps, duration_s)`` in order: forward and
            leftward speed in the heading frame [m/s], turning rate [rad/s], how long
            [s]. The walk takes ``ceil(total duration / step period)`` steps and a
            closing one.
        start: the (left, right) soles it stands on (default: side by side at the
            origin, heading 0); their durations, if any, are dropped. The pelvis pose
            starts at their midpoint, heading their mean.
        first_support: the foot that supports the first step (default:
            ``gait.first_support``).
        robot: its soles: landings are also kept ``limits.min_gap_m`` clear of the
            support sole (default: the limits alone).
        landed: the start sole that has just landed, for a walk that goes on (a
            replan): the unicycle then starts from the pose that sole belongs to (half
            a step width to its side), where the walk's own unicycle was, instead of
            from the soles' midpoint, half a step behind it.

    Raises:
        ConfigError: a bad segment, start or support foot, or too many steps.
    """
    segs = _checked(segments)
    period = gait.single_support_s + gait.double_support_s
    total = sum(seg[3] for seg in segs)
    n = legs_needed(f"a velocity command of {total:g} s", total / period)
    first = gait.first_support if first_support is None else first_support
    if first not in ("left", "right"):
        raise ConfigError(f"first_support={first!r} is not valid: use left or right")
    left, right = _start(gait, start)
    width = gait.step_width_m
    pose: Pose = ((left.x_m + right.x_m) / 2, (left.y_m + right.y_m) / 2,
                  (left.yaw_rad + right.yaw_rad) / 2)  # fmt: skip
    if landed is not None:
        if landed not in ("left", "right"):
            raise ConfigError(f"landed={landed!r} is not valid: use left or right")
        pose = _pelvis_of(left if landed == "left" else right, width)
    rows, last = [left, right], {"left": left, "right": right}
    swing = other_foot(first)
    for k in range(n):
        pose = _integrate(pose, segs, k * period, min((k + 1) * period, total))
        target = foot_at(swing, pose, width)
        landing = _clip(last[other_foot(swing)], last[swing], target, limits, width, robot)
        if np.abs(landing.pose - target.pose).max() > 1e-12:
            pose = _pelvis_of(landing, width)
        rows.append(landing)
        last[swing] = landing
        swing = other_foot(swing)
    support = last[other_foot(swing)]
    rows.append(_place(support, swing, 0.0, width, support.yaw_deg))
    return FootstepPlan(tuple(rows))


def from_velocity(
    gait: GaitParams,
    limits: StepLimits,
    vx_mps: float,
    vy_mps: float,
    wz_radps: float,
    duration_s: float,
    *,
    start: tuple[Footstep, Footstep] | None = None,
    first_support: str | None = None,
    robot: RobotParams | None = None,
) -> FootstepPlan:
    """The footsteps of one velocity command held for ``duration_s`` [s].

    ``vx_mps`` forward and ``vy_mps`` leftward in the heading frame [m/s], ``wz_radps``
    turning left [rad/s]; the rest as :func:`from_schedule`, of which it is the one
    segment case.
    """
    return from_schedule(gait, limits, [(vx_mps, vy_mps, wz_radps, duration_s)], start=start,
                         first_support=first_support, robot=robot)  # fmt: skip
