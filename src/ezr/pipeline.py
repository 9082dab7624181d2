"""The main jobs, end to end: plan, add the joint motion, check against the multibody ZMP.

These functions join the planner (:mod:`ezr.planner`), the robot model
(:mod:`ezr.robot`), the inverse kinematics (:mod:`ezr.ik`) and MuJoCo inverse dynamics
(:mod:`ezr.multibody`); the CLI calls them.
"""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ezr.params import IAMR_MODES, Config
from ezr.pattern import SUPPORT_DOUBLE, SUPPORT_LEFT, SUPPORT_RIGHT, Pattern
from ezr.planner import plan

if TYPE_CHECKING:
    import mujoco

    from ezr.multibody import MultibodyZmp

__all__ = [
    "add_joints",
    "multibody_check",
    "plan_and_check",
    "plan_pattern",
    "support_labels",
    "with_multibody",
]


def add_joints(pattern: Pattern, model: mujoco.MjModel | None = None) -> Pattern:
    """Solve the CoM-based inverse kinematics of every sample and add ``q`` and the pelvis.

    Raises:
        KinematicsError: a sample is unreachable or singular; the message names the gait
            parameters that set the reach (stride, step width, CoM height) and the sample.
    """
    from ezr.errors import KinematicsError
    from ezr.ik import CoMIK
    from ezr.robot import JOINT_NAMES, load_model

    model = load_model() if model is None else model
    try:
        result = CoMIK(model).solve_pattern(
            pattern.t, pattern.com_pos, pattern.foot_left, pattern.foot_right
        )
    except KinematicsError as exc:
        cfg = pattern.meta["config"]
        raise KinematicsError(
            f"stride_m={cfg['gait']['stride_m']} is out of reach for the model (step_width_m="
            f"{cfg['gait']['step_width_m']}, com_height_m={cfg['robot']['com_height_m']:.4f}): "
            f"{exc}"
        ) from exc
    return pattern.with_joints(result.q, JOINT_NAMES, result.base_pos, result.base_quat)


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
    from ezr.multibody import multibody_zmp
    from ezr.robot import load_model

    if pattern.q is None or pattern.base_pos is None or pattern.base_quat is None:
        raise ValueError("the pattern has no joint motion: call add_joints first")
    model = load_model() if model is None else model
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
    single = pattern.support != SUPPORT_DOUBLE
    err = mb.error(pattern.zmp_ref, single)
    metrics = {
        "rms_x_m": float(err.rms_m[0]),
        "rms_y_m": float(err.rms_m[1]),
        "max_x_m": float(err.max_m[0]),
        "max_y_m": float(err.max_m[1]),
        "rms_norm_m": err.rms_norm_m,
        "max_norm_m": err.max_norm_m,
        "samples": err.count,
        "angmom_rate_max_nm": np.abs(mb.angmom_rate[single]).max(axis=0).tolist(),
        "planner_iamr_max_nm": np.abs(pattern.iamr[single]).max(axis=0).tolist(),
    }
    return mb, metrics


def with_multibody(pattern: Pattern, mb: MultibodyZmp) -> Pattern:
    """A copy of ``pattern`` carrying the multibody ZMP and centroidal L̇ as extra arrays."""
    extra = dict(pattern.extra)
    extra["multibody_zmp"] = mb.zmp
    extra["multibody_angmom_rate"] = mb.angmom_rate
    return dataclasses.replace(pattern, extra=extra)


def plan_pattern(config: Config | None = None, *, joints: bool = True) -> Pattern:
    """Plan a walk and, with ``joints``, add its joint motion for the packaged model."""
    pattern = plan(config)
    return add_joints(pattern) if joints else pattern


def plan_and_check(
    config: Config, modes: tuple[str, ...] = IAMR_MODES
) -> tuple[Pattern, dict[str, dict[str, Any]]]:
    """Plan ``config`` with joints and multibody figures, and check every IAMR mode.

    Returns:
        The pattern of ``config``'s own IAMR mode (with ``multibody_zmp`` and
        ``multibody_angmom_rate`` among its extra arrays), and the multibody ZMP metrics
        of each mode in ``modes``, the walk otherwise the same.
    """
    from ezr.robot import load_model

    model = load_model()
    own = config.planner.iamr_mode
    results: dict[str, dict[str, Any]] = {}
    main: Pattern | None = None
    for mode in dict.fromkeys((own, *modes)):
        pattern = add_joints(plan(config.replace(planner={"iamr_mode": mode})), model)
        mb, metrics = multibody_check(pattern, model)
        results[mode] = metrics
        if mode == own:
            main = with_multibody(pattern, mb)
    assert main is not None
    return main, results
