"""Multibody ZMP by inverse dynamics: statics and a moving CoM against the cart-table."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from ezr.errors import SimulationError
from ezr.robots.ik import CoMIK
from ezr.robots.model import load_model
from ezr.robots.multibody import multibody_zmp

STATIC_ZMP_TOL_M = 1e-6
FORCE_RTOL = 1e-9
DT = 0.001
ANGMOM_TOL = 1e-3  # [N·m], finite-difference noise of the independent estimate


@pytest.fixture(scope="module")
def model() -> mujoco.MjModel:
    return load_model()


def _stand_motion(model: mujoco.MjModel, n: int) -> dict[str, np.ndarray]:
    key = model.key("stand")
    qpos = np.tile(key.qpos, (n, 1))
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, key.id)
    mujoco.mj_forward(model, data)
    return {
        "t": np.arange(n) * DT,
        "q": qpos[:, 7:],
        "base_pos": qpos[:, :3],
        "base_quat": qpos[:, 3:7],
        "foot_left": np.tile(data.site("left_sole").xpos, (n, 1)),
        "foot_right": np.tile(data.site("right_sole").xpos, (n, 1)),
        "support": np.full(n, "double"),
        "com": np.tile(data.subtree_com[0], (n, 1)),
    }


def test_standing_still_zmp_is_com_projection(model: mujoco.MjModel) -> None:
    motion = _stand_motion(model, 20)
    com = motion.pop("com")
    result = multibody_zmp(model, **motion)
    mass = mujoco.mj_getTotalmass(model)
    g = -model.opt.gravity[2]
    np.testing.assert_allclose(result.zmp, com[:, :2], atol=STATIC_ZMP_TOL_M)
    np.testing.assert_allclose(result.force[:, 2], mass * g, rtol=FORCE_RTOL)
    np.testing.assert_allclose(result.force[:, :2], 0.0, atol=1e-9)
    np.testing.assert_allclose(result.angmom_rate, 0.0, atol=1e-9)
    err = result.error(com[:, :2])
    assert err.max_norm_m < STATIC_ZMP_TOL_M and err.count == 20


def test_static_zmp_with_rotated_and_shifted_base(model: mujoco.MjModel) -> None:
    """A tilted, displaced pelvis checks the free-joint moment's frame and point."""
    motion = _stand_motion(model, 5)
    motion.pop("com")
    angle = 0.3
    quat = np.array([np.cos(angle / 2), 0.2, -0.5, 0.8])
    quat[1:] *= np.sin(angle / 2) / np.linalg.norm(quat[1:])
    motion["base_quat"] = np.tile(quat, (5, 1))
    motion["base_pos"] = motion["base_pos"] + [0.3, -0.2, 0.1]
    result = multibody_zmp(model, **motion)
    data = mujoco.MjData(model)
    data.qpos[:] = np.concatenate([motion["base_pos"][0], quat, motion["q"][0]])
    mujoco.mj_forward(model, data)
    np.testing.assert_allclose(result.zmp, np.tile(data.subtree_com[0][:2], (5, 1)), atol=1e-9)


def test_moving_com_zmp_matches_centroidal_dynamics(model: mujoco.MjModel) -> None:
    """Sway the CoM with feet fixed: force = m (c'' - g), ZMP from Newton-Euler about the CoM."""
    ik = CoMIK(load_model(scene=False))
    t = np.arange(0.0, 1.0, DT)
    n = t.size
    com_z = 0.5746787
    com = np.zeros((n, 3))
    com[:, 0] = 0.02 * np.sin(2 * np.pi * t)
    com[:, 1] = 0.04 * np.sin(2 * np.pi * t)
    com[:, 2] = com_z
    left = np.tile([0.0, 0.08, 0.0], (n, 1))
    right = np.tile([0.0, -0.08, 0.0], (n, 1))
    sol = ik.solve_pattern(t, com, left, right)
    result = multibody_zmp(
        model, t, sol.q, sol.base_pos, sol.base_quat, left, right, np.full(n, "double")
    )
    mass = mujoco.mj_getTotalmass(model)
    g = -model.opt.gravity[2]
    acc = np.gradient(np.gradient(com, t, axis=0), t, axis=0)
    inner = slice(5, n - 5)
    np.testing.assert_allclose(result.com, com, atol=1e-5)
    np.testing.assert_allclose(
        result.force[inner], mass * (acc[inner] + [0, 0, g]), rtol=1e-3, atol=0.05
    )
    # Newton-Euler about the CoM with zero horizontal floor moment at p = (px, py, 0).
    f = result.force
    dl = result.angmom_rate
    px = com[:, 0] - (com[:, 2] * f[:, 0] + dl[:, 1]) / f[:, 2]
    py = com[:, 1] - (com[:, 2] * f[:, 1] - dl[:, 0]) / f[:, 2]
    np.testing.assert_allclose(result.zmp[:, 0], px, atol=1e-5)
    np.testing.assert_allclose(result.zmp[:, 1], py, atol=1e-5)
    # Independent: centroidal angular momentum from mj_subtreeVel, differentiated.
    data = mujoco.MjData(model)
    qvel = np.gradient(sol.qpos[:, :3], t, axis=0)  # base orientation is constant
    qvel_joints = np.gradient(sol.q, t, axis=0)
    angmom = np.zeros((n, 3))
    for k in range(n):
        data.qpos[:] = sol.qpos[k]
        data.qvel[:3] = qvel[k]
        data.qvel[3:6] = 0.0
        data.qvel[6:] = qvel_joints[k]
        mujoco.mj_forward(model, data)
        mujoco.mj_subtreeVel(model, data)
        angmom[k] = data.subtree_angmom[1]
    angmom_rate = np.gradient(angmom, t, axis=0)
    np.testing.assert_allclose(result.angmom_rate[inner], angmom_rate[inner], atol=ANGMOM_TOL)
    assert np.abs(result.angmom_rate).max() > 10 * ANGMOM_TOL  # a real, nonzero effect


def test_error_method_and_bad_inputs(model: mujoco.MjModel) -> None:
    motion = _stand_motion(model, 4)
    com = motion.pop("com")
    result = multibody_zmp(model, **motion)
    err = result.error(com[:, :2] + [0.01, 0.0], mask=[True, True, False, False])
    np.testing.assert_allclose(err.rms_m, [0.01, 0.0], atol=1e-6)
    assert err.count == 2
    with pytest.raises(SimulationError, match="mask selects no sample"):
        result.error(com[:, :2], mask=np.zeros(4, dtype=bool))
    motion["q"] = motion["q"][:, :12]
    with pytest.raises(SimulationError, match=r"q has shape \(4, 12\): expected \(4, 13\)"):
        multibody_zmp(model, **motion)
