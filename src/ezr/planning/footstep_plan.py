"""Footstep plans: the one entry point :func:`footstep_plan`, and the layer's public names.

A plan (:class:`FootstepPlan`) lists the soles a walk stands on, steps to and stops on
(:mod:`~ezr.planning.footstep_list`); it is read from a file
(:mod:`~ezr.planning.footstep_files`), generated from a few figures
(:mod:`~ezr.planning.footstep_walks`, :mod:`~ezr.planning.footstep_velocity`) and
checked against the robot's step limits (:mod:`~ezr.planning.footstep_check`).
``[footsteps] walk`` chooses which.
"""

from __future__ import annotations

from ezr.errors import ConfigError
from ezr.params import Config
from ezr.planning.footstep_check import check_plan, check_timing, sole_distance
from ezr.planning.footstep_files import read_footsteps, write_footsteps_csv
from ezr.planning.footstep_list import Foot, Footstep, FootstepPlan
from ezr.planning.footstep_velocity import Segment, from_schedule, from_velocity
from ezr.planning.footstep_walks import arc, backward, sidestep, straight, turn_in_place

__all__ = [
    "Foot",
    "Footstep",
    "FootstepPlan",
    "Segment",
    "arc",
    "backward",
    "check_plan",
    "check_timing",
    "footstep_plan",
    "from_schedule",
    "from_velocity",
    "read_footsteps",
    "sidestep",
    "sole_distance",
    "straight",
    "turn_in_place",
    "write_footsteps_csv",
]


def _generated(config: Config) -> FootstepPlan:
    """The plan of a generated walk (any ``walk`` but straight and file)."""
    f, gait, limits = config.footsteps, config.gait, config.footsteps.limits
    if f.walk == "arc":
        return arc(gait, limits, f.radius_m, f.turn_deg)
    if f.walk == "turn_in_place":
        return turn_in_place(gait, limits, f.turn_deg, robot=config.robot)
    if f.walk == "sidestep":
        return sidestep(gait, limits, f.distance_m, f.direction)
    if f.walk == "backward":
        return backward(gait, limits, f.distance_m)
    if f.walk == "velocity":
        return from_velocity(gait, limits, f.vx_mps, f.vy_mps, f.wz_radps, f.duration_s,
                             robot=config.robot)  # fmt: skip
    raise ConfigError(f"[footsteps] walk={f.walk!r} is not a generated walk")  # pragma: no cover


def _figures(config: Config) -> str:
    """The ``[footsteps]`` keys a generated walk is made of, for its errors."""
    f = config.footsteps
    keys = {
        "arc": ("radius_m", "turn_deg"),
        "turn_in_place": ("turn_deg",),
        "sidestep": ("distance_m", "direction"),
        "backward": ("distance_m",),
        "velocity": ("vx_mps", "vy_mps", "wz_radps", "duration_s"),
    }[f.walk]
    return ", ".join(f"{k}={getattr(f, k)!r}" for k in keys)


def footstep_plan(config: Config) -> FootstepPlan:
    """The footstep plan of a configuration, checked: what the planner walks.

    ``[footsteps] walk``: ``straight`` is ``[gait]``'s straight walk (:func:`straight`,
    the designer's, checked as before by :class:`~ezr.params.Config` and the planner's reach
    check); ``file`` reads ``[footsteps] file`` (:func:`read_footsteps`); the others are
    generated from ``[footsteps]``' figures. Every plan but ``straight`` is checked
    against the robot's soles and ``[footsteps]``' step limits (:func:`check_plan`) and
    its own durations against the control period (:func:`check_timing`).

    Raises:
        ConfigError: the file or the figures do not make a plan, or the plan breaks a
            step limit; the message names the footstep and, for a file, the file.
    """
    f = config.footsteps
    if f.walk == "straight":
        return straight(config.gait)
    if f.walk == "file":
        plan = read_footsteps(f.file)
        where = f"footstep list {f.file!r}"
    else:
        where = f"[footsteps] walk={f.walk!r} ({_figures(config)})"
        try:
            plan = _generated(config)
        except ConfigError as exc:
            raise ConfigError(f"{where}: {exc}") from None
    try:
        check_plan(plan, config.robot, config.gait, f.limits)
        check_timing(plan, config)
    except ConfigError as exc:
        raise ConfigError(f"{where}: {exc}") from None
    return plan
