"""Footstep plans generated from a few figures: straight, arc, turn, side step, backward.

Every generator starts standing at the origin, feet side by side (sole centers at
y = ±step_width/2, heading 0), and ends standing, feet side by side at the walk's final
pose; the feet's midpoint is the walk's "pelvis" pose (x, y, heading), each foot half a
step width to its side. Steps are as few as the step limits allow.
The velocity commands (:func:`from_velocity`, :func:`from_schedule`) are in
:mod:`~ezr.planning.footstep_velocity`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from ezr.errors import ConfigError
from ezr.limits import MAX_FOOTSTEPS
from ezr.params import GaitParams, RobotParams, StepLimits
from ezr.planning.footstep_check import landing_problem
from ezr.planning.footstep_list import Foot, Footstep, FootstepPlan, other_foot

__all__ = [
    "Pose",
    "arc",
    "backward",
    "foot_at",
    "legs_needed",
    "sidestep",
    "stance",
    "straight",
    "turn_in_place",
]

#: Halvings of the search for the narrowest stance a turn in place clears the soles on.
STANCE_SEARCH_STEPS = 14
#: A turn in place splits its pairs at most this many times finer than ``max_yaw_deg``.
MAX_TURN_SPLITS = 8
#: A pose of the feet's midpoint: x [m], y [m], heading [rad], world frame.
Pose = tuple[float, float, float]


def foot_at(foot: str, pose: Pose, width: float) -> Footstep:
    """The sole of ``foot`` half of ``width`` [m] to its side of the midpoint ``pose``."""
    x, y, heading = pose
    half = width / 2 if foot == "left" else -width / 2
    return Footstep(
        "left" if foot == "left" else "right",
        x - half * math.sin(heading),
        y + half * math.cos(heading),
        math.degrees(heading),
    )


def stance(pose: Pose, width: float) -> tuple[Footstep, Footstep]:
    """Both soles side by side about the midpoint ``pose``, ``width`` [m] apart: (left, right)."""
    return foot_at("left", pose, width), foot_at("right", pose, width)


def legs_needed(what: str, needed: float, per: int = 1, extra: int = 1) -> int:
    """Legs of a walk, ``needed`` rounded up (at least 1); refused past MAX_FOOTSTEPS.

    The walk has ``per`` landings per leg and ``extra`` more (a closing step).
    """
    n = max(1, math.ceil(needed - 1e-9))
    if n * per + extra > MAX_FOOTSTEPS:
        raise ConfigError(
            f"{what} needs {n * per + extra} steps: at most {MAX_FOOTSTEPS} are allowed "
            "(ezr.limits.MAX_FOOTSTEPS); take a shorter walk"
        )
    return n


def _plan(width: float, landings: Sequence[tuple[str, Pose]]) -> FootstepPlan:
    """The plan standing at the origin, then each (foot, midpoint pose) landing."""
    rows = [*stance((0.0, 0.0, 0.0), width)]
    rows += [foot_at(foot, pose, width) for foot, pose in landings]
    return FootstepPlan(tuple(rows))


def _alternating(first_swing: str, poses: Sequence[Pose]) -> list[tuple[str, Pose]]:
    """A landing per pose, the feet alternating, then the closing one at the last pose."""
    feet = [first_swing, other_foot(first_swing)]
    out = [(feet[k % 2], pose) for k, pose in enumerate(poses)]
    return [*out, (feet[len(poses) % 2], poses[-1])]


def _pairs(lead: str, poses: Sequence[Pose]) -> list[tuple[str, Pose]]:
    """Two landings per pose: the leading foot, then the other closing beside it."""
    return [(foot, pose) for pose in poses for foot in (lead, other_foot(lead))]


def _finite(name: str, value: float, positive: bool = False, nonzero: bool = False) -> None:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise ConfigError(f"{name}={value!r} must be a finite number")
    if positive and value <= 0.0:
        raise ConfigError(f"{name}={value!r} must be > 0")
    if nonzero and value == 0.0:
        raise ConfigError(f"{name}={value!r} does not turn: valid is a finite angle ≠ 0")


def _stride(gait: GaitParams, limits: StepLimits, what: str) -> float:
    stride = min(gait.stride_m, limits.max_length_m)
    if stride <= 0.0:
        raise ConfigError(
            f"{what} needs a stride: stride_m={gait.stride_m} does not advance (valid: > 0)"
        )
    return stride


def straight(gait: GaitParams) -> FootstepPlan:
    """``[gait]``'s straight walk, the footsteps of :func:`ezr.planning.footsteps.design_steps`.

    Standing at x = 0, y = ±step_width/2; step k (from 0) supports on
    ``gait.first_support`` for even k and its swing foot lands at x = (k+1)·stride on
    its own side, except the last step's, which lands beside the support foot at
    x = k·stride: ``gait.steps`` landings, heading 0 throughout.
    """
    first = other_foot(gait.first_support)
    poses = [((k + 1) * gait.stride_m, 0.0, 0.0) for k in range(gait.steps - 1)]
    return _plan(gait.step_width_m, _alternating(first, poses))


def arc(gait: GaitParams, limits: StepLimits, radius_m: float, turn_deg: float) -> FootstepPlan:
    """A walk along a circle: the feet's midpoint on a circle of ``radius_m``.

    The circle starts at the origin tangent to x; ``turn_deg`` > 0 turns left (its
    center at (0, radius_m)), < 0 right. The feet land half a step width either side of
    the circle, heading along its tangent, at equal angles (the inner foot, on the
    turn's side, first), then the last step closes beside, at heading ``turn_deg`` and
    midpoint ``(R sin|φ|, sign(φ) R (1 - cos φ))``. The angle per step is the largest
    that keeps the outer foot's arc between consecutive footsteps within
    ``min(gait.stride_m, limits.max_length_m)`` and each foot's turn in one swing (two
    steps of the path) within ``limits.max_yaw_deg``.

    Raises:
        ConfigError: a radius inside the stance (below ``step_width_m / 2``), a zero
            turn or too many steps.
    """
    width = gait.step_width_m
    _finite("radius_m", radius_m, positive=True)
    _finite("turn_deg", turn_deg, nonzero=True)
    if radius_m < width / 2:
        raise ConfigError(
            f"radius_m={radius_m} is inside the stance: valid is at least step_width_m / 2 "
            f"= {width / 2:g} (walk='turn_in_place' turns on the spot)"
        )
    phi = math.radians(turn_deg)
    stride = _stride(gait, limits, "an arc")
    per_step = min(stride / (radius_m + width / 2), math.radians(limits.max_yaw_deg) / 2)
    n = legs_needed(f"an arc of radius_m={radius_m}, turn_deg={turn_deg}", abs(phi) / per_step)
    sign = 1.0 if phi >= 0 else -1.0

    def on_circle(angle: float) -> Pose:
        return (radius_m * math.sin(abs(angle)), sign * radius_m * (1 - math.cos(angle)), angle)

    poses = [on_circle(phi * k / n) for k in range(1, n + 1)]
    return _plan(width, _alternating("left" if sign > 0 else "right", poses))


def turn_in_place(
    gait: GaitParams, limits: StepLimits, turn_deg: float, *, robot: RobotParams | None = None
) -> FootstepPlan:
    """A turn on the spot: the feet rotate about their midpoint at the origin.

    In pairs of steps: the inner foot (the left for ``turn_deg`` > 0, a left turn) turns
    and steps about the midpoint, opening the feet (toes apart, heels closer), then the
    outer foot closes beside it at the same heading; every pair turns by the same
    angle, at most ``limits.max_yaw_deg``. (Leading with the outer foot would bring its
    toe in as far as the inner heel comes now, toes in.) A sole turning about a point
    half a stance away swings its heel inward by about ``foot_length_m / 2 *
    sin(angle)``: with ``robot``, the feet turn at the widest angle whose steps all keep
    the step limits, on a stance widened as little as that needs (at most
    ``max_width_m``; MARI-3: 30° a pair on a 0.22 m stance rather than 15° on 0.16 m),
    and two last steps close it to ``step_width_m``. Ends side by side at heading
    ``turn_deg``, midpoint at the origin.

    Raises:
        ConfigError: a zero turn, no angle and stance that keep the limits, or too many
            steps.
    """
    _finite("turn_deg", turn_deg, nonzero=True)
    what = f"a turn of turn_deg={turn_deg}"
    n = legs_needed(what, abs(turn_deg) / limits.max_yaw_deg, 2, 2)
    phi = math.radians(turn_deg)
    lead: Foot = "left" if turn_deg > 0 else "right"
    half = gait.step_width_m / 2
    if robot is not None:
        n, half = _turn_stance(gait, limits, robot, lead, phi, n, what)
    return _turn(gait.step_width_m, lead, phi, n, half, n)


def _turn(width: float, lead: Foot, phi: float, n: int, half: float, pairs: int) -> FootstepPlan:
    """The first ``pairs`` of ``n`` turn pairs on a stance of ``2 * half`` [m], then closing."""
    rows = [*stance((0.0, 0.0, 0.0), width)]
    for j in range(1, pairs + 1):
        pose = (0.0, 0.0, phi * j / n)
        rows += [foot_at(lead, pose, 2 * half), foot_at(other_foot(lead), pose, 2 * half)]
    if half > width / 2 + 1e-12:  # close the widened stance
        pose = (0.0, 0.0, phi * pairs / n)
        rows += [foot_at(lead, pose, width), foot_at(other_foot(lead), pose, width)]
    return FootstepPlan(tuple(rows))


def _turn_stance(
    gait: GaitParams,
    limits: StepLimits,
    robot: RobotParams,
    lead: Foot,
    phi: float,
    n: int,
    what: str,
) -> tuple[int, float]:
    """The fewest turn pairs, and the narrowest half stance [m], whose steps keep the limits.

    The first two pairs and the closing steps stand for the walk: later pairs are the
    second one turned. Pairs of less than an eighth of ``max_yaw_deg`` are not tried.

    Raises:
        ConfigError: no such turn: the first step limit that the smallest angle breaks.
    """

    def problem(n: int, half: float) -> str | None:
        plan = _turn(gait.step_width_m, lead, phi, n, half, min(n, 2))
        for s, lift, i in plan.swings():
            text = landing_problem(plan.rows[s], plan.rows[lift], plan.rows[i], robot, limits)
            if text is not None:
                where = {"support": f"footstep {s + 1}", "liftoff": f"footstep {lift + 1}"}
                return f"footstep {i + 1} ({plan.rows[i].foot}): {text.format(**where)}"
        return None

    narrow, wide = gait.step_width_m / 2, max(limits.max_width_m / 2, gait.step_width_m / 2)
    for _ in range((MAX_TURN_SPLITS - 1) * n + 1):
        if problem(n, narrow) is None:
            return n, narrow
        if (last := problem(n, wide)) is None:
            lo, hi = narrow, wide
            for _ in range(STANCE_SEARCH_STEPS):
                mid = (lo + hi) / 2
                lo, hi = (lo, mid) if problem(n, mid) is None else (mid, hi)
            return n, hi
        smallest = abs(phi) / n
        n = legs_needed(what, n + 1, 2, 2)
    raise ConfigError(
        f"{what} finds no turn per pair of at least {math.degrees(smallest):.1f}° that keeps "
        f"the step limits on any stance up to max_width_m={limits.max_width_m}: {last}"
    )


def sidestep(
    gait: GaitParams, limits: StepLimits, distance_m: float, direction: str
) -> FootstepPlan:
    """Side steps: the feet's midpoint moves ``distance_m`` to ``direction``, heading 0.

    In pairs of steps: the foot on that side steps out, opening the stance to at most
    ``limits.max_width_m``, then the other closes to ``step_width_m``; every pair moves
    the midpoint by the same distance, at most ``max_width_m - step_width_m``.

    Raises:
        ConfigError: a direction other than left or right, a distance not > 0, a
            stance already at ``max_width_m``, or too many steps.
    """
    if direction not in ("left", "right"):
        raise ConfigError(f"direction={direction!r} is not valid: use left or right")
    _finite("distance_m", distance_m, positive=True)
    width = gait.step_width_m
    room = limits.max_width_m - width
    if room <= 0.0:
        raise ConfigError(
            f"step_width_m={width} leaves no room for a side step: max_width_m="
            f"{limits.max_width_m} must be wider"
        )
    n = legs_needed(f"a side step of distance_m={distance_m}", distance_m / room, 2, 0)
    sign = 1.0 if direction == "left" else -1.0
    poses = [(0.0, sign * distance_m * j / n, 0.0) for j in range(1, n + 1)]
    return _plan(width, _pairs(direction, poses))


def backward(gait: GaitParams, limits: StepLimits, distance_m: float) -> FootstepPlan:
    """A straight walk backward: the feet's midpoint moves ``distance_m`` back, heading 0.

    The straight walk's pattern mirrored (:func:`straight`): the swing foot of
    ``gait.first_support``'s first step lands first, every landing a step of
    ``distance_m / n`` behind the support sole, at most
    ``min(gait.stride_m, limits.max_length_m)``, the last beside.

    Raises:
        ConfigError: a distance not > 0, a gait of no stride, or too many steps.
    """
    _finite("distance_m", distance_m, positive=True)
    stride = _stride(gait, limits, "a backward walk")
    n = legs_needed(f"a backward walk of distance_m={distance_m}", distance_m / stride)
    poses = [(-distance_m * k / n, 0.0, 0.0) for k in range(1, n + 1)]
    return _plan(gait.step_width_m, _alternating(other_foot(gait.first_support), poses))
