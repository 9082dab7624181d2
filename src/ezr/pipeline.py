"""The main jobs, end to end: plan a walk and add the joint motion of the model.

These functions join the planner (:mod:`ezr.planner`), the robot model
(:mod:`ezr.robot`) and the inverse kinematics (:mod:`ezr.ik`); the CLI calls them.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ezr.params import Config
from ezr.pattern import Pattern
from ezr.planner import plan

if TYPE_CHECKING:
    import mujoco

__all__ = ["add_joints", "plan_pattern"]


def add_joints(pattern: Pattern, model: mujoco.MjModel | None = None) -> Pattern:
    """Solve the CoM-based inverse kinematics of every sample and add ``q`` and the pelvis.

    Raises:
        KinematicsError: a sample is unreachable or singular.
    """
    from ezr.ik import CoMIK
    from ezr.robot import JOINT_NAMES, load_model

    model = load_model() if model is None else model
    result = CoMIK(model).solve_pattern(
        pattern.t, pattern.com_pos, pattern.foot_left, pattern.foot_right
    )
    return pattern.with_joints(result.q, JOINT_NAMES, result.base_pos, result.base_quat)


def plan_pattern(config: Config | None = None, *, joints: bool = True) -> Pattern:
    """Plan a walk and, with ``joints``, add its joint motion for the packaged model."""
    pattern = plan(config)
    return add_joints(pattern) if joints else pattern
