"""The compiled centroidal dynamics against MuJoCo's inverse dynamics."""

import mujoco
import numpy as np
import pytest

from ezr.params import Config
from ezr.pipeline import plan_pattern, support_labels
from ezr.robots.centroidal import Centroidal, differentiate
from ezr.robots.model import load_model
from ezr.robots.multibody import motion_derivatives, multibody_zmp

REL_TOL = 1e-6


@pytest.fixture(scope="module")
def model():
    return load_model()


@pytest.fixture(scope="module")
def walk():
    return plan_pattern(Config().replace(gait={"steps": 3}))


def _random_motion(model, n=40, seed=3):
    """A smooth motion that turns the pelvis about every axis (not only the level one)."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, 0.4, n)
    key = model.key("stand").qpos
    qpos = np.tile(key, (n, 1))
    for i in range(model.nq):
        if 3 <= i < 7:
            continue
        a, f, ph = rng.uniform(0.02, 0.2), rng.uniform(0.5, 3.0), rng.uniform(0, 2 * np.pi)
        qpos[:, i] += a * np.sin(2 * np.pi * f * t + ph)
    angles = 0.3 * np.column_stack([np.sin(3 * t), np.cos(2 * t) - 1, np.sin(5 * t + 1)])
    for k in range(n):
        quat = np.zeros(4)
        mujoco.mju_axisAngle2Quat(quat, angles[k] / np.linalg.norm(angles[k]),
                                  np.linalg.norm(angles[k]))  # fmt: skip
        qpos[k, 3:7] = quat
    return t, qpos


def test_differences_match_mujoco_differentiate_pos(model):
    t, qpos = _random_motion(model)
    qvel, qacc = differentiate(t, qpos)
    ref_vel, ref_acc = motion_derivatives(model, t, qpos)
    np.testing.assert_allclose(qvel, ref_vel, rtol=0, atol=1e-10)
    np.testing.assert_allclose(qacc, ref_acc, rtol=0, atol=1e-8)


def test_centroidal_rate_equals_mujoco_inverse_dynamics_on_a_turning_motion(model):
    t, qpos = _random_motion(model)
    ours = Centroidal(model).evaluate(t, qpos)
    feet = np.zeros((len(t), 3))
    ref = multibody_zmp(model, t, qpos[:, 7:], qpos[:, :3], qpos[:, 3:7], feet, feet,
                        np.full(len(t), "double"))  # fmt: skip
    scale = np.abs(ref.angmom_rate).max()
    assert scale > 1.0  # the motion is not trivial
    assert np.abs(ours.angmom_rate - ref.angmom_rate).max() < REL_TOL * scale
    assert np.abs(ours.force - ref.force).max() < REL_TOL * np.abs(ref.force).max()
    np.testing.assert_allclose(ours.com, ref.com, rtol=0, atol=1e-12)


def test_centroidal_zmp_of_a_planned_walk_equals_mujoco(model, walk):
    qpos = np.hstack([walk.base_pos, walk.base_quat, walk.q])
    ours = Centroidal(model).evaluate(walk.t, qpos)
    ref = multibody_zmp(model, walk.t, walk.q, walk.base_pos, walk.base_quat, walk.foot_left,
                        walk.foot_right, support_labels(walk.support))  # fmt: skip
    scale = np.abs(ref.angmom_rate).max()
    assert scale > 10.0  # the swing legs' momentum
    assert np.abs(ours.angmom_rate - ref.angmom_rate).max() < REL_TOL * scale
    np.testing.assert_allclose(ours.zmp, ref.zmp, rtol=0, atol=1e-9)


def test_bad_input_is_reported(model):
    c = Centroidal(model)
    with pytest.raises(Exception, match=r"qpos has shape \(3, 5\)"):
        c.evaluate([0.0, 0.1, 0.2], np.zeros((3, 5)))
    with pytest.raises(Exception, match="strictly increasing"):
        c.evaluate([0.0, 0.1, 0.1], np.tile(model.key("stand").qpos, (3, 1)))
