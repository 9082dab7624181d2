"""The MARI-3 model: compiles, holds its stand keyframe, and its planner figures."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from ezr.robots.model import HIP_HEIGHT_STAND_M, JOINT_NAMES, load_model, standing_robot_params

STAND_SECONDS = 2.0
MAX_DROP_M = 0.01
MAX_TILT_RAD = np.radians(1.0)
COM_TOL_M = 1e-6
INERTIA_TOL = 1e-9


def _stand(model: mujoco.MjModel) -> mujoco.MjData:
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("stand").id)
    mujoco.mj_forward(model, data)
    return data


@pytest.mark.parametrize("scene", [True, False])
def test_model_compiles_with_joint_order(scene: bool) -> None:
    model = load_model(scene=scene)
    assert model.nq == 7 + 13 and model.nu == 13
    assert model.joint(0).name == "root" and model.body(1).name == "pelvis"
    assert tuple(model.joint(i).name for i in range(1, model.njnt)) == JOINT_NAMES
    assert tuple(model.joint(model.actuator_trnid[i, 0]).name for i in range(13)) == JOINT_NAMES
    assert model.opt.timestep <= 0.001
    for name in ("right_sole", "left_sole", "torso"):
        model.site(name)


def test_axis_conventions() -> None:
    model = load_model(scene=False)
    for name in JOINT_NAMES:
        axis = model.jnt_axis[model.joint(name).id]
        expected = {"roll": [1, 0, 0], "yaw": [0, 0, 1]}.get(name.rsplit("_", 1)[-1], [0, 1, 0])
        np.testing.assert_array_equal(axis, expected, err_msg=name)


def test_stand_keyframe_geometry() -> None:
    model = load_model()
    data = _stand(model)
    right = data.site("right_sole").xpos
    left = data.site("left_sole").xpos
    np.testing.assert_allclose(right, [0.0, -0.08, 0.0], atol=COM_TOL_M)
    np.testing.assert_allclose(left, [0.0, 0.08, 0.0], atol=COM_TOL_M)
    np.testing.assert_allclose(data.subtree_com[0][:2], 0.5 * (left + right)[:2], atol=COM_TOL_M)
    assert data.qpos[2] == pytest.approx(HIP_HEIGHT_STAND_M, abs=1e-6)
    np.testing.assert_allclose(data.ctrl, data.qpos[7:], atol=1e-12)
    # feet flat, pelvis level
    for body in ("pelvis", "right_foot", "left_foot"):
        np.testing.assert_allclose(data.xmat[model.body(body).id], np.eye(3).ravel(), atol=1e-12)


def test_scene_holds_stand_without_warnings() -> None:
    model = load_model()
    data = _stand(model)
    z0 = float(data.qpos[2])
    max_tilt = 0.0
    for _ in range(round(STAND_SECONDS / model.opt.timestep)):
        mujoco.mj_step(model, data)
        z_axis = data.xmat[model.body("pelvis").id].reshape(3, 3)[:, 2]
        max_tilt = max(max_tilt, float(np.arccos(np.clip(z_axis[2], -1.0, 1.0))))
    assert z0 - data.qpos[2] < MAX_DROP_M
    assert max_tilt < MAX_TILT_RAD
    assert all(data.warning[i].number == 0 for i in range(len(data.warning)))
    assert np.all(np.isfinite(data.qpos))


def test_standing_params_match_mujoco() -> None:
    model = load_model()
    params = standing_robot_params(model)
    data = _stand(model)
    assert params.mass_kg == pytest.approx(mujoco.mj_getTotalmass(model), rel=1e-12)
    # Independent: MuJoCo's com-based body inertias (about the root subtree CoM) summed.
    cinert = data.cinert[1:].sum(axis=0)
    expected = np.array(
        [
            [cinert[0], cinert[3], cinert[4]],
            [cinert[3], cinert[1], cinert[5]],
            [cinert[4], cinert[5], cinert[2]],
        ]
    )
    np.testing.assert_allclose(params.inertia, expected, atol=INERTIA_TOL)
    # cinert is about subtree_com of the root (pelvis) = whole-body CoM here.
    np.testing.assert_allclose(cinert[6:9], 0.0, atol=1e-9)
    assert params.com_height_m == pytest.approx(data.subtree_com[0][2], abs=1e-12)
    assert params.foot_length_m == pytest.approx(0.22)
    assert params.foot_width_m == pytest.approx(0.12)
    assert params.hip_width_m == pytest.approx(0.16)
    assert params.leg_length_m == pytest.approx(0.59)
    assert params.com_above_hip_m == pytest.approx(
        params.com_height_m - HIP_HEIGHT_STAND_M, abs=1e-6
    )
