"""The main jobs, end to end: plan, add the joint motion, check against the multibody ZMP.

These functions join the planner (:mod:`ezr.planning.planner`), the robot model
(:mod:`ezr.robots.model`), the inverse kinematics (:mod:`ezr.robots.ik`) and MuJoCo inverse dynamics
(:mod:`ezr.robots.multibody`); the CLI calls them.
"""

from __future__ import annotations

import dataclasses
import functools
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ezr.params import Config, as_config
from ezr.pattern import SUPPORT_DOUBLE, SUPPORT_LEFT, SUPPORT_RIGHT, Pattern
from ezr.planning.planner import plan as plan_one_pass

if TYPE_CHECKING:
    from collections.abc import Callable

    import mujoco

    from ezr.robots.multibody import MultibodyZmp

__all__ = [
    "add_joints",
    "check_joint_limits",
    "multibody_check",
    "plan",
    "plan_and_check",
    "plan_pattern",
    "support_labels",
    "support_margin",
    "with_multibody",
]


def add_joints(pattern: Pattern, model: mujoco.MjModel | None = None) -> Pattern:
    """Solve the CoM-based inverse kinematics of every sample and add ``q`` and the pelvis.

    Raises:
        KinematicsError: a sample is unreachable or singular; the message names the gait
            parameters that set the reach (stride, step width, CoM height) and the sample.
    """
    from ezr.errors import KinematicsError
    from ezr.robots.leg_ik import make_ik
    from ezr.robots.model import load_model
    from ezr.robots.registry import get_robot

    model = load_model(robot=pattern.robot) if model is None else model
    try:
        result = make_ik(model, pattern.robot).solve_pattern(
            pattern.t,
            pattern.com_pos,
            pattern.foot_left,
            pattern.foot_right,
            yaw=pattern.yaw,
            pitch=pattern.pitch,
        )
    except KinematicsError as exc:
        raise KinematicsError(f"{pattern.config.reach_hint()}: {exc}") from exc
    names = get_robot(pattern.robot).joint_names
    return pattern.with_joints(result.q, names, result.base_pos, result.base_quat)


def support_labels(support: NDArray[np.int64]) -> NDArray[np.str_]:
    """Pattern support codes (0, 1, 2) as ``"double"``, ``"left"``, ``"right"``."""
    labels = np.full(support.shape, "double", dtype="<U6")
    labels[support == SUPPORT_LEFT] = "left"
    labels[support == SUPPORT_RIGHT] = "right"
    return labels


def multibody_check(
    pattern: Pattern, model: mujoco.MjModel | None = None
) -> tuple[MultibodyZmp, dict[str, Any]]:
    """The ZMP of the whole robot along the planned joint motion, against ``zmp_ref``.

    Velocities and accelerations come from the pattern by finite differences; MuJoCo's
    inverse dynamics gives the floor wrench and so the multibody ZMP and the centroidal
    angular momentum rate. The error is taken over single-support samples.

    Returns:
        The multibody figures and a metrics dict (RMS and maximum error per axis and of
        the planar norm [m], sample count, and the largest centroidal L̇ per axis [N·m]).
    """
    from ezr.errors import ConfigError
    from ezr.robots.model import load_model
    from ezr.robots.multibody import NoZmpError, multibody_zmp

    if pattern.q is None or pattern.base_pos is None or pattern.base_quat is None:
        raise ValueError("the pattern has no joint motion: call add_joints first")
    model = load_model(robot=pattern.robot) if model is None else model
    try:
        mb = multibody_zmp(
            model,
            pattern.t,
            pattern.q,
            pattern.base_pos,
            pattern.base_quat,
            pattern.foot_left,
            pattern.foot_right,
            support_labels(pattern.support),
        )
    except NoZmpError as exc:
        gait = pattern.config.gait
        raise ConfigError(
            f"the planned motion is not realizable on the floor ({exc}); its accelerations "
            f"are set by swing_rise_s={gait.swing_rise_s}, foot_height_m="
            f"{gait.foot_height_m}, single_support_s={gait.single_support_s}, "
            f"double_support_s={gait.double_support_s} and stride_m={gait.stride_m}: "
            "make the swing slower or lower"
        ) from exc
    single = pattern.support != SUPPORT_DOUBLE
    err = mb.error(pattern.zmp_ref, single)
    margin = support_margin(pattern, mb.zmp)
    robot_ldot = mb.angmom_rate[single, :2]
    planner_ldot = pattern.iamr[single]
    metrics = {
        "iamr_mode": pattern.meta.get("iamr_mode"),
        "rms_x_m": float(err.rms_m[0]),
        "rms_y_m": float(err.rms_m[1]),
        "max_x_m": float(err.max_m[0]),
        "max_y_m": float(err.max_m[1]),
        "rms_norm_m": err.rms_norm_m,
        "max_norm_m": err.max_norm_m,
        "samples": err.count,
        "angmom_rate_max_nm": np.abs(mb.angmom_rate[single]).max(axis=0).tolist(),
        "planner_iamr_max_nm": np.abs(planner_ldot).max(axis=0).tolist(),
        "iamr_correlation": [_correlation(planner_ldot[:, i], robot_ldot[:, i]) for i in (0, 1)],
        "iamr_rms_error_nm": np.sqrt(np.mean((planner_ldot - robot_ldot) ** 2, axis=0)).tolist(),
        "single_support_margin_min_m": float(np.min(margin[single])),
        "double_support_margin_min_m": float(np.min(margin[~single])),
        "yaw_friction_margin": _yaw_friction(pattern, mb, model, single),
    }
    if "multibody" in pattern.meta:
        history = pattern.meta["multibody"]
        metrics["iterations"] = history["passes"]
        metrics["iteration_history"] = history["history"]
    return mb, metrics


def _yaw_friction(
    pattern: Pattern, mb: MultibodyZmp, model: mujoco.MjModel, single: NDArray[np.bool_]
) -> float:
    """The single support's yaw friction margin (:mod:`ezr.planning.yaw_friction`).

    The planned ZMP and CoM motion, the robot's L̇_z along the joint motion, and the
    sliding friction of the robot's foot geoms (a contact's is the larger of its two
    geoms'; the packaged floors' is 1, no more than the feet's).
    """
    from ezr.planning.yaw_friction import yaw_friction_margin
    from ezr.robots.registry import get_robot

    robot = pattern.config.robot
    left = pattern.support == SUPPORT_LEFT
    sole = np.where(left[:, None], pattern.foot_left[:, :2], pattern.foot_right[:, :2])
    yaw = pattern.headings
    sole_yaw = np.where(left, yaw[:, 1], yaw[:, 2])
    sites = get_robot(pattern.robot).sole_sites.values()
    feet = [int(model.site(name).bodyid[0]) for name in sites]
    friction = float(model.geom_friction[np.isin(model.geom_bodyid, feet), 0].max())
    half = np.array([robot.foot_length_m, robot.foot_width_m]) / 2
    margin, _ = yaw_friction_margin(
        pattern.com_pos[single], pattern.com_acc[single], pattern.zmp_ref[single],
        mb.angmom_rate[single, 2], sole[single], sole_yaw[single], half, robot.mass_kg,
        pattern.config.planner.gravity_mps2, friction,
    )  # fmt: skip
    return margin


def _correlation(a: NDArray[np.float64], b: NDArray[np.float64]) -> float | None:
    """Pearson correlation of two series; None when either is constant."""
    if np.std(a) < 1e-12 or np.std(b) < 1e-12:
        return None
    return float(np.corrcoef(a, b)[0, 1])


def support_margin(pattern: Pattern, zmp: NDArray[np.float64]) -> NDArray[np.float64]:
    """Signed distance of a ZMP series to the planned support polygon, positive inside [m].

    The polygon is the support foot's sole rectangle (``foot_length_m`` ×
    ``foot_width_m`` of the pattern's robot, level, turned by the sole's planned heading)
    in single support and the convex hull of both soles in double support; a sole
    pitched onto its toe or heel supports on that edge only
    (:func:`ezr.planning.foot_roll.contact_corners`).

    Args:
        pattern: the pattern whose feet and support phases define the polygons.
        zmp: (N, 2) ZMP in the world frame [m].
    """
    from ezr.planning.support_polygon import (
        signed_distance_to_polygon,
        sole_boxes,
        support_polygons,
    )

    robot = pattern.config.robot
    half = np.array([robot.foot_length_m, robot.foot_width_m]) / 2
    yaw = pattern.headings
    left = sole_boxes(np.ascontiguousarray(pattern.foot_left[:, :2]),
                      np.ascontiguousarray(yaw[:, 1]), half)  # fmt: skip
    right = sole_boxes(np.ascontiguousarray(pattern.foot_right[:, :2]),
                       np.ascontiguousarray(yaw[:, 2]), half)  # fmt: skip
    if pattern.pitch is not None:
        from ezr.planning.foot_roll import contact_corners

        pitch = pattern.pitches
        left = contact_corners(left, pitch[:, 0], robot.foot_length_m)
        right = contact_corners(right, pitch[:, 1], robot.foot_length_m)
    return signed_distance_to_polygon(zmp, support_polygons(pattern.support, left, right))


def with_multibody(pattern: Pattern, mb: MultibodyZmp) -> Pattern:
    """A copy of ``pattern`` carrying the multibody ZMP and centroidal L̇ as extra arrays."""
    extra = dict(pattern.extra)
    extra["multibody_zmp"] = mb.zmp
    extra["multibody_angmom_rate"] = mb.angmom_rate
    return dataclasses.replace(pattern, extra=extra)


def plan(config: Config | None = None) -> Pattern:
    """Plan a walk from standing to standing (``[footsteps]``), in the config's IAMR mode.

    The one-body modes (``euler``, ``euler_inertia_rate``, ``zero``) are the planner
    alone (:func:`ezr.planning.planner.plan`: numpy and numba, no robot model); the
    ``multibody`` mode is the whole iteration with the robot's model
    (:func:`ezr.consistency.plan_multibody`), whose pattern has its joint motion.

    Raises:
        ConfigError: ``config`` is not a :class:`Config`, or a parameter makes the walk
            impossible.
        ConvergenceError: a boundary-value problem or the ``multibody`` iteration does
            not converge.
        KinematicsError: (``multibody``) a planned sample is out of the legs' reach or
            its joints' ranges.
    """
    config = as_config(config)
    if config.planner.iamr_mode == "multibody":
        return plan_pattern(config)
    return plan_one_pass(config)


def plan_pattern(
    config: Config | None = None,
    *,
    joints: bool = True,
    model: mujoco.MjModel | None = None,
    planned: Callable[[Pattern], None] | None = None,
) -> Pattern:
    """Plan a walk and, with ``joints``, add its joint motion for the packaged model.

    The ``multibody`` IAMR mode always has its joint motion: its plan is iterated with it.
    Every joint motion is checked against the model's joint ranges
    (:func:`check_joint_limits`). ``planned`` is called with a one-body mode's plan
    before its joint motion is solved (e.g. to start drawing it).
    """
    config = as_config(config)
    if not (joints or config.planner.iamr_mode == "multibody"):
        return plan_one_pass(config)
    return _with_joints(config, model, planned)[0]


def _with_joints(
    config: Config, model: mujoco.MjModel | None, planned: Callable[[Pattern], None] | None
) -> tuple[Pattern, mujoco.MjModel]:
    """:func:`plan_pattern` with joints, and the model they were solved on.

    A one-body plan is made (and given to ``planned``) before the model is loaded, so
    that what starts from it does not wait for MuJoCo's import.
    """
    if config.planner.iamr_mode == "multibody":
        from ezr.consistency import plan_multibody

        model = _planning_model(config.robot.name) if model is None else model
        pattern = plan_multibody(config, model).pattern
    else:
        pattern = plan_one_pass(config)
        if planned is not None:
            planned(pattern)
        model = _planning_model(config.robot.name) if model is None else model
        pattern = add_joints(pattern, model)
    check_joint_limits(pattern, model)  # the same model the joints were solved on
    return pattern, model


@functools.cache
def _planning_model(robot: str) -> mujoco.MjModel:
    """The packaged robot's model this process's plans solve their joints on, loaded once.

    Planning reads it and changes nothing; a copy per plan is 46 ms for the G1's.
    """
    from ezr.robots.model import load_model

    return load_model(robot=robot)


#: A planned joint may pass its range by this much (rounding of the IK's solution) [rad].
JOINT_LIMIT_TOL_RAD = 1e-6


def check_joint_limits(pattern: Pattern, model: mujoco.MjModel | None = None) -> None:
    """Refuse a joint motion no robot can make: a joint out of its range, the pelvis low.

    Args:
        pattern: a pattern with its joint motion.
        model: the robot's model (the pattern's robot's bare model when None).

    Raises:
        KinematicsError: a limited joint leaves its range (by more than
            :data:`JOINT_LIMIT_TOL_RAD`) or the pelvis is not above both soles; the
            message names the joint, the value, the range, the time and the parameters
            that set the posture.
    """
    from ezr.errors import KinematicsError
    from ezr.robots.model import joint_ranges, load_model

    if pattern.q is None or pattern.joint_names is None or pattern.base_pos is None:
        raise ValueError("the pattern has no joint motion: call add_joints first")
    model = load_model(scene=False, robot=pattern.robot) if model is None else model
    config = pattern.config
    for i, name, low, high in joint_ranges(model, pattern.joint_names):
        q = pattern.q[:, i]
        excess = np.maximum(low - q, q - high)
        k = int(np.argmax(excess))
        if excess[k] > JOINT_LIMIT_TOL_RAD:
            raise KinematicsError(
                f"joint {name} reaches {np.degrees(q[k]):.1f}° at t={pattern.t[k]:.3f} s, "
                f"outside its range [{np.degrees(low):.1f}°, {np.degrees(high):.1f}°]; the "
                f"posture is set by com_height_m={config.robot.com_height_m:.4f}, stride_m="
                f"{config.gait.stride_m}, step_width_m={config.gait.step_width_m} and "
                f"foot_height_m={config.gait.foot_height_m}"
            )
    soles = np.maximum(pattern.foot_left[:, 2], pattern.foot_right[:, 2])
    low_pelvis = pattern.base_pos[:, 2] <= soles
    if np.any(low_pelvis):
        k = int(np.flatnonzero(low_pelvis)[0])
        raise KinematicsError(
            f"the pelvis is at z={pattern.base_pos[k, 2]:.3f} m at t={pattern.t[k]:.3f} s, "
            f"not above the soles; com_height_m={config.robot.com_height_m} is "
            "too low for the robot"
        )


def plan_and_check(
    config: Config,
    modes: tuple[str, ...] = (),
    planned: Callable[[Pattern], None] | None = None,
) -> tuple[Pattern, dict[str, dict[str, Any]]]:
    """Plan ``config`` with joints and multibody figures, and check it (and other modes).

    Args:
        config: the parameters.
        modes: further IAMR modes to plan and check the same walk in (e.g.
            :data:`ezr.params.IAMR_MODES` for the all-modes table); ``config``'s own mode is
            always checked.
        planned: called with ``config``'s own pattern as soon as it is planned, before
            its check (e.g. to start drawing it); in a one-body mode also before its
            joint motion is solved, with the plan alone.

    Returns:
        The pattern of ``config``'s own IAMR mode (with ``multibody_zmp`` and
        ``multibody_angmom_rate`` among its extra arrays), and the multibody ZMP metrics
        of each mode checked, the walk otherwise the same.
    """
    own = config.planner.iamr_mode
    results: dict[str, dict[str, Any]] = {}
    main: Pattern | None = None
    model: mujoco.MjModel | None = None  # loaded once, by the first plan
    for mode in dict.fromkeys((own, *modes)):
        early = planned if mode == own else None
        mode_config = config.replace(planner={"iamr_mode": mode})
        pattern, model = _with_joints(mode_config, model, early)
        if mode == own and planned is not None:
            planned(pattern)
        mb, metrics = multibody_check(pattern, model)
        results[mode] = metrics
        if mode == own:
            main = with_multibody(pattern, mb)
    assert main is not None
    return main, results
