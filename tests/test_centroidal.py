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


def _yawed_motion(model, t, seed=5):
    """A pelvis upright and turning (yaw past π), walking and bobbing, every joint moving.

    Returns ``qpos``, ``qvel`` and ``qacc`` (N, ·), the rates exact (analytic).
    """
    rng = np.random.default_rng(seed)
    key = model.key("stand").qpos
    nj, col = model.nq - 7, t[:, None]
    amp, f, ph = rng.uniform(0.05, 0.2, nj), rng.uniform(2.0, 8.0, nj), rng.uniform(0, 6, nj)
    qpos = np.zeros((t.size, model.nq))
    qvel, qacc = np.zeros((t.size, model.nv)), np.zeros((t.size, model.nv))
    qpos[:, 7:] = key[7:] + amp * np.sin(f * col + ph)
    qvel[:, 6:] = amp * f * np.cos(f * col + ph)
    qacc[:, 6:] = -amp * f**2 * np.sin(f * col + ph)
    qpos[:, 0:3] = np.column_stack([0.3 * t, 0.1 * np.sin(2 * t), key[2] + 0.02 * np.sin(3 * t)])
    qvel[:, 0:3] = np.column_stack([0.3 + 0 * t, 0.2 * np.cos(2 * t), 0.06 * np.cos(3 * t)])
    qacc[:, 0:3] = np.column_stack([0 * t, -0.4 * np.sin(2 * t), -0.18 * np.sin(3 * t)])
    psi = 2.5 + 1.5 * t + 0.2 * np.sin(4 * t)
    qpos[:, 3], qpos[:, 6] = np.cos(psi / 2), np.sin(psi / 2)
    qvel[:, 5], qacc[:, 5] = 1.5 + 0.8 * np.cos(4 * t), -3.2 * np.sin(4 * t)  # body z = world z
    return qpos, qvel, qacc


def _momentum(model, qpos, qvel):
    """MuJoCo's centroidal angular momentum [kg m²/s], CoM velocity [m/s] and CoM [m]."""
    data = mujoco.MjData(model)
    out = np.zeros((3, qpos.shape[0], 3))
    for k in range(qpos.shape[0]):
        data.qpos[:], data.qvel[:] = qpos[k], qvel[k]
        mujoco.mj_forward(model, data)
        mujoco.mj_subtreeVel(model, data)
        out[:, k] = data.subtree_angmom[1], data.subtree_linvel[1], data.subtree_com[1]
    return out


@pytest.mark.parametrize("name", ["mari3", "g1", "talos"])
def test_centroidal_dynamics_of_a_yawed_turning_pelvis_equal_mujocos_momentum(name):
    """L̇ and the ZMP against central differences of MuJoCo's own momentum (mj_subtreeVel),
    for the compiled recursion (exact rates) and both planners' routes (sampled motion)."""
    from ezr.robots.centroidal_kernel import centroidal

    model = load_model(robot=name)
    t = np.arange(0.0, 0.3, 1e-3)
    qpos, qvel, qacc = _yawed_motion(model, t)
    h = 1e-5
    plus, minus = (_momentum(model, *_yawed_motion(model, t + s)[:2]) for s in (h, -h))
    ldot_ref, acc_ref = (plus[:2] - minus[:2]) / (2 * h)
    dyn = Centroidal(model)
    com, acc, _, ldot = centroidal(qpos, qvel, qacc, dyn.gravity, *dyn._tree)
    scale = np.abs(ldot_ref).max()
    assert scale > 1.0 and np.ptp(2 * np.arctan2(qpos[:, 6], qpos[:, 3])) > 0.5  # it turns
    assert np.abs(ldot - ldot_ref).max() < 1e-7 * scale
    np.testing.assert_allclose(acc, acc_ref, rtol=0, atol=1e-6)
    gravity = np.array([0.0, 0.0, dyn.gravity])
    fx, fy, fz = (model.body_subtreemass[1] * (acc_ref + gravity)).T  # the floor's force
    (lx, ly, _), (cx, cy, cz) = ldot_ref.T, com.T
    zmp_ref = np.column_stack([cx - (ly + cz * fx) / fz, cy + (lx - cz * fy) / fz])
    ours = dyn.evaluate(t, qpos)
    feet = np.zeros((t.size, 3))
    mj = multibody_zmp(model, t, qpos[:, 7:], qpos[:, :3], qpos[:, 3:7], feet, feet,
                       np.full(t.size, "double"))  # fmt: skip
    inner = slice(1, -1)  # central differences of the samples: second order inside
    for route in (ours, mj):
        assert np.abs(route.angmom_rate - ldot_ref)[inner].max() < 2e-5 * scale
        np.testing.assert_allclose(route.zmp[inner], zmp_ref[inner], rtol=0, atol=1e-6)


@pytest.mark.parametrize("name", ["g1", "talos"])
def test_the_lumped_upper_body_gives_the_whole_trees_dynamics(name):
    from ezr import robots
    from ezr.robots.leg_ik import make_ik

    model = load_model(robot=name)
    pattern = plan_pattern(robots.config(name).replace(
        gait={"steps": 2}, planner={"iamr_mode": "multibody"}))  # fmt: skip
    qpos = np.hstack([pattern.base_pos, pattern.base_quat, pattern.q])
    frozen = make_ik(model, name).q_stand[7:]
    lumped = Centroidal(model, frozen=frozen)
    assert lumped._lumped is not None and len(lumped._lumped[0][0]) == 14
    whole = Centroidal(model).evaluate(pattern.t, qpos)
    fast = lumped.evaluate(pattern.t, qpos)
    np.testing.assert_allclose(fast.angmom_rate, whole.angmom_rate, atol=1e-9)
    np.testing.assert_allclose(fast.com, whole.com, atol=1e-12)
    np.testing.assert_allclose(fast.force, whole.force, atol=1e-9)
    # A hinge off the legs that moves (an arm's last) is not the lumped body's motion:
    # the whole tree evaluates it.
    waving = qpos.copy()
    waving[:, lumped._lumped[1][-1]] += 0.3 * np.sin(2.0 * pattern.t)
    moved = lumped.evaluate(pattern.t, waving).angmom_rate
    np.testing.assert_array_equal(moved, Centroidal(model).evaluate(pattern.t, waving).angmom_rate)
