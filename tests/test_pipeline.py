"""A planned walk end to end: joint motion and the multibody ZMP check."""

import mujoco
import numpy as np
import pytest

from ezr import plan, robots
from ezr.errors import ConfigError, KinematicsError
from ezr.params import IAMR_MODES, Config
from ezr.pipeline import check_joint_limits, plan_and_check, plan_pattern
from ezr.robots.model import load_model

FK_TOL_M = 1e-5


@pytest.fixture(scope="module")
def walk():
    return plan_pattern(Config().replace(gait={"steps": 3}))


def test_forward_kinematics_of_the_joint_pattern_reproduces_com_and_feet(walk):
    model = load_model()
    data = mujoco.MjData(model)
    qpos = np.hstack([walk.base_pos, walk.base_quat, walk.q])
    left, right = model.site("left_sole").id, model.site("right_sole").id
    for k in range(len(walk)):
        data.qpos[:] = qpos[k]
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        assert np.max(np.abs(data.subtree_com[0] - walk.com_pos[k])) < FK_TOL_M, k
        assert np.max(np.abs(data.site_xpos[left] - walk.foot_left[k])) < FK_TOL_M, k
        assert np.max(np.abs(data.site_xpos[right] - walk.foot_right[k])) < FK_TOL_M, k


def test_joint_pattern_keeps_the_heuristic_and_joint_names(walk):
    names = [str(n) for n in walk.joint_names]
    q = dict(zip(names, walk.q.T, strict=True))
    for side in ("left", "right"):
        np.testing.assert_array_equal(q[f"{side}_hip_yaw"], 0.0)
        np.testing.assert_allclose(q[f"{side}_hip_roll"] + q[f"{side}_ankle_roll"], 0.0, atol=1e-12)
        total = q[f"{side}_hip_pitch"] + q[f"{side}_knee"] + q[f"{side}_ankle_pitch"]
        np.testing.assert_allclose(total, 0.0, atol=1e-9)
    np.testing.assert_array_equal(q["waist_yaw"], 0.0)


def test_multibody_check_per_mode():
    pattern, results = plan_and_check(Config().replace(gait={"steps": 3}), IAMR_MODES)
    assert set(results) == set(IAMR_MODES)
    mb = pattern.extra["multibody_zmp"]
    assert mb.shape == (len(pattern), 2)
    assert pattern.extra["multibody_angmom_rate"].shape == (len(pattern), 3)
    single = pattern.support != 0
    err = mb[single] - pattern.zmp_ref[single]
    np.testing.assert_allclose(results["euler"]["rms_x_m"], np.sqrt(np.mean(err[:, 0] ** 2)))
    # Coming to rest in the last double support, the whole robot moves almost as one body
    # over the fixed feet: the multibody ZMP is within millimetres of the point-mass ZMP (the
    # last two samples, with one-sided differences, left out).
    tail = slice(-100, -2)
    np.testing.assert_allclose(mb[tail], pattern.zmp_ref[tail], atol=3e-3)


@pytest.mark.parametrize(("robot", "com_height_m"), [("mari3", 0.05), ("talos", 0.3)])
def test_a_plan_past_a_joint_range_is_refused_naming_the_joint(robot, com_height_m):
    # A knee or hip bent past its stop is a posture the robot cannot take: no valid plan.
    config = robots.config(robot).replace(robot={"com_height_m": com_height_m}, gait={"steps": 2})
    with pytest.raises(
        KinematicsError, match=r"joint \w+ reaches -?[\d.]+° at t=.* outside its range"
    ):
        plan_pattern(config)


def test_every_default_plan_keeps_its_joints_in_range():
    for robot in robots.robot_names():
        pattern = plan_pattern(robots.config(robot).replace(gait={"steps": 2}))
        check_joint_limits(pattern)  # raises past a range


def test_plan_refuses_what_is_not_a_config():
    with pytest.raises(ConfigError, match=r"config=5 is not a Config"):
        plan(5)  # type: ignore[arg-type]


def test_plans_share_the_robots_model_and_leave_it_as_it_was():
    from ezr import pipeline

    model = pipeline._planning_model("mari3")
    assert pipeline._planning_model("mari3") is model  # loaded once per process

    def saved() -> bytes:
        buffer = np.zeros(mujoco.mj_sizeModel(model), dtype=np.uint8)
        mujoco.mj_saveModel(model, None, buffer)
        return buffer.tobytes()

    before = saved()
    for mode in ("euler", "multibody"):
        pipeline.plan_pattern(robots.config("mari3").replace(
            gait={"steps": 2}, planner={"iamr_mode": mode}))  # fmt: skip
    assert saved() == before
