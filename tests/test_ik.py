"""CoM-based IK: kinematics against MuJoCo, Jacobian, FK(IK(P)) = P, errors."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from ezr.errors import KinematicsError
from ezr.robots.ik import HEURISTIC_MAP, CoMIK, expand_heuristic, reduce_heuristic
from ezr.robots.model import load_model

SEED = 20100503
FK_TOL_M = 1e-10
IK_TOL_M = 1e-6
PATTERN_TOL_M = 1e-5
JAC_RTOL = 1e-5
JAC_ATOL = 1e-8
FD_STEP_RAD = 1e-6


@pytest.fixture(scope="module")
def ik() -> CoMIK:
    return CoMIK(load_model(scene=False))


def _random_q6(rng: np.random.Generator) -> np.ndarray:
    """Bent-knee configurations around the stand posture."""
    q6 = np.empty(6)
    for k in (0, 3):
        q6[k] = rng.uniform(-0.15, 0.15)  # hip roll
        q6[k + 1] = rng.uniform(-0.9, -0.1)  # hip pitch
        q6[k + 2] = rng.uniform(-0.7, 0.0)  # ankle pitch
        if -(q6[k + 1] + q6[k + 2]) < 0.3:
            q6[k + 2] = -0.3 - q6[k + 1]
    return q6


def _mujoco_fk(model: mujoco.MjModel, qpos: np.ndarray) -> mujoco.MjData:
    data = mujoco.MjData(model)
    data.qpos[:] = qpos
    mujoco.mj_kinematics(model, data)
    mujoco.mj_comPos(model, data)
    return data


def test_heuristic_map_roundtrip() -> None:
    q6 = np.array([0.1, -0.4, -0.3, -0.05, -0.6, -0.2])
    q13 = expand_heuristic(q6)
    np.testing.assert_array_equal(reduce_heuristic(q13), q6)
    np.testing.assert_allclose(HEURISTIC_MAP @ q6, q13, atol=1e-15)


def test_kinematics_match_mujoco(ik: CoMIK) -> None:
    rng = np.random.default_rng(SEED)
    model = ik.model
    for _ in range(20):
        q13 = rng.uniform(-0.5, 0.5, 13)  # any joint angles, not only (17)
        data = _mujoco_fk(model, np.concatenate([[0, 0, 0, 1, 0, 0, 0], q13]))
        com, right, left = ik.com_and_soles(q13)
        np.testing.assert_allclose(com, data.subtree_com[0], atol=FK_TOL_M)
        np.testing.assert_allclose(right, data.site("right_sole").xpos, atol=FK_TOL_M)
        np.testing.assert_allclose(left, data.site("left_sole").xpos, atol=FK_TOL_M)
        p_cr, p_lr = ik.fk(q13)
        np.testing.assert_allclose(p_cr, com - right, atol=FK_TOL_M)
        np.testing.assert_allclose(p_lr, left - right, atol=FK_TOL_M)


def test_jacobian_matches_mujoco_and_finite_differences(ik: CoMIK) -> None:
    rng = np.random.default_rng(SEED + 1)
    model = ik.model
    for _ in range(10):
        q6 = _random_q6(rng)
        jac = ik.jacobian(q6)
        # Central finite differences of fk through the heuristic.
        fd = np.zeros((6, 6))
        for c in range(6):
            dq = np.zeros(6)
            dq[c] = FD_STEP_RAD
            plus = np.concatenate(ik.fk(expand_heuristic(q6 + dq)))
            minus = np.concatenate(ik.fk(expand_heuristic(q6 - dq)))
            fd[:, c] = (plus - minus) / (2 * FD_STEP_RAD)
        np.testing.assert_allclose(jac, fd, rtol=JAC_RTOL, atol=JAC_ATOL)
        # MuJoCo's subtree-CoM and site Jacobians mapped through (17).
        data = _mujoco_fk(model, np.concatenate([[0, 0, 0, 1, 0, 0, 0], expand_heuristic(q6)]))
        jc = np.zeros((3, model.nv))
        jr = np.zeros((3, model.nv))
        jl = np.zeros((3, model.nv))
        mujoco.mj_jacSubtreeCom(model, data, jc, 1)
        mujoco.mj_jacSite(model, data, jr, None, model.site("right_sole").id)
        mujoco.mj_jacSite(model, data, jl, None, model.site("left_sole").id)
        expected = np.vstack([jc - jr, jl - jr])[:, 6:] @ HEURISTIC_MAP
        np.testing.assert_allclose(jac, expected, atol=1e-12)


def test_fk_of_ik_is_target(ik: CoMIK) -> None:
    rng = np.random.default_rng(SEED + 2)
    for _ in range(50):
        p_cr, p_lr = ik.fk(expand_heuristic(_random_q6(rng)))  # feasible by construction
        q13, iterations = ik.solve(p_cr, p_lr)
        got_cr, got_lr = ik.fk(q13)
        np.testing.assert_allclose(got_cr, p_cr, atol=IK_TOL_M)
        np.testing.assert_allclose(got_lr, p_lr, atol=IK_TOL_M)
        assert iterations <= ik.max_iter
        # heuristic (17), exactly
        for base in (0, 6):
            assert q13[base] == 0.0  # hip yaw
            assert q13[base + 1] + q13[base + 5] == 0.0  # roll
            assert abs(q13[base + 2] + q13[base + 3] + q13[base + 4]) <= 1e-15  # pitch
        assert q13[12] == 0.0


def test_left_support_form_uses_eq19(ik: CoMIK) -> None:
    rng = np.random.default_rng(SEED + 3)
    p_cr, p_lr = ik.fk(expand_heuristic(_random_q6(rng)))
    p_cl, p_rl = p_cr - p_lr, -p_lr
    q_left, _ = ik.solve_left(p_cl, p_rl)
    q_right, _ = ik.solve(p_cr, p_lr)
    np.testing.assert_allclose(q_left, q_right, atol=1e-9)


def test_solve_pattern_reproduces_targets_in_mujoco(ik: CoMIK) -> None:
    model = ik.model
    dt = 0.001
    t = np.arange(0.0, 1.0, dt)
    n = t.size
    com = np.zeros((n, 3))
    com[:, 0] = 0.03 * np.sin(2 * np.pi * t)
    com[:, 1] = 0.06 * np.sin(np.pi * t)
    stand_z = ik.com_and_soles(ik.q_stand)[0][2] - ik.com_and_soles(ik.q_stand)[1][2]
    com[:, 2] = stand_z - 0.01 * (1 - np.cos(2 * np.pi * t))
    right = np.tile([0.0, -0.08, 0.0], (n, 1))
    left = np.tile([0.0, 0.08, 0.0], (n, 1))
    swing = (t > 0.3) & (t < 0.9)
    s = (t[swing] - 0.3) / 0.6
    left[swing, 0] = 0.15 * (s - np.sin(2 * np.pi * s) / (2 * np.pi))
    left[swing, 2] = 0.04 * np.sin(np.pi * s) ** 2
    left[t >= 0.9, 0] = 0.15
    result = ik.solve_pattern(t, com, left, right)
    assert result.q.shape == (n, 13) and result.base_quat.shape == (n, 4)
    assert result.iterations.max() <= 3
    data = mujoco.MjData(model)
    for k in range(0, n, 7):
        data.qpos[:] = result.qpos[k]
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        np.testing.assert_allclose(data.subtree_com[0], com[k], atol=PATTERN_TOL_M)
        np.testing.assert_allclose(data.site("left_sole").xpos, left[k], atol=PATTERN_TOL_M)
        np.testing.assert_allclose(data.site("right_sole").xpos, right[k], atol=PATTERN_TOL_M)


def test_unreachable_target_names_time_and_target(ik: CoMIK) -> None:
    t = np.array([0.0, 0.001, 0.002])
    com = np.array([[0.0, 0.08, 0.57], [0.0, 0.08, 0.57], [0.0, 0.08, 0.7]])
    right = np.tile([0.0, -0.08, 0.0], (3, 1))
    left = np.tile([0.0, 0.08, 0.0], (3, 1))
    with pytest.raises(KinematicsError, match=r"t=0\.0020 s .*P_CR=\[0\.0, 0\.16, 0\.7\]"):
        ik.solve_pattern(t, com, left, right)
    with pytest.raises(KinematicsError, match=r"single solve.*P_CR=\[0\.0, 0\.08, 0\.7\]"):
        ik.solve([0.0, 0.08, 0.7], [0.0, 0.16, 0.0])


def test_bad_shapes_are_reported(ik: CoMIK) -> None:
    with pytest.raises(KinematicsError, match=r"com_pos has shape \(2, 2\)"):
        ik.solve_pattern([0.0, 1.0], np.zeros((2, 2)), np.zeros((2, 3)), np.zeros((2, 3)))


def test_generic_leg_ik_reproduces_the_heuristic_solution_on_mari3(ik: CoMIK) -> None:
    """Pelvis upright and feet level are the heuristic's (17) own constraints: the generic
    IK of a 6-DOF-leg biped must find the same joint motion on the MARI-3 model."""
    from ezr import Config
    from ezr.planning.planner import plan
    from ezr.robots import get_robot
    from ezr.robots.leg_ik import LegIK

    pattern = plan(Config().replace(gait={"steps": 2}))
    sl = slice(900, 1300)  # standing start into the first single support
    args = (pattern.t[sl], pattern.com_pos[sl], pattern.foot_left[sl], pattern.foot_right[sl])
    heuristic = ik.solve_pattern(*args)
    generic = LegIK(load_model(), get_robot("mari3")).solve_pattern(*args)
    np.testing.assert_allclose(generic.q, heuristic.q, atol=1e-7)
    np.testing.assert_allclose(generic.base_pos, heuristic.base_pos, atol=1e-7)


@pytest.mark.parametrize("name", ["g1", "mari3"])
def test_compiled_leg_jacobian_equals_mujoco(name: str) -> None:
    from ezr.robots import get_robot
    from ezr.robots.leg_ik import LegIK
    from ezr.robots.leg_ik_kernel import residual_jacobian

    model = load_model(robot=name)
    leg_ik = LegIK(model, get_robot(name))
    rng = np.random.default_rng(1)
    qpos = leg_ik.q_stand.copy()
    # The IK moves the leg hinges only; the rest of the body is lumped on the pelvis at
    # the standing posture (its tree keeps the pelvis and the legs' bodies).
    qpos[leg_ik.leg_qadr] += rng.normal(0.0, 0.05, len(leg_ik.leg_qadr))
    qpos[0:3] += [0.01, -0.02, 0.03]
    assert leg_ik._tree.parent.shape[0] == 14  # world, pelvis, 2 x 6 leg bodies
    target = rng.normal(0.0, 0.1, 15)
    res_mj, jac_mj = leg_ik._residual(qpos, target, True)
    args = (qpos[0:3].copy(), qpos[7:].copy(), target, leg_ik._legs)
    res, jac = residual_jacobian(*args, leg_ik._tree)
    np.testing.assert_allclose(res, res_mj, atol=1e-12)
    np.testing.assert_allclose(jac, jac_mj, atol=1e-12)


def test_the_small_solver_is_lapacks_solution_and_refuses_a_singular_matrix():
    from ezr.robots.small_linalg import solve_into

    rng = np.random.default_rng(7)
    for n in (2, 6, 15):
        a = rng.normal(size=(n, n)) + n * np.eye(n)
        b = rng.normal(size=n)
        x = np.empty(n)
        assert solve_into(a, b, np.empty((n, n)), x)
        np.testing.assert_allclose(x, np.linalg.solve(a, b), rtol=1e-12, atol=1e-12)
    singular = np.ones((15, 15))
    assert not solve_into(singular, np.ones(15), np.empty((15, 15)), np.empty(15))


def test_the_small_reductions_are_numbas_array_expressions_to_the_bit():
    import numba

    from ezr.robots.small_linalg import copy_into, max_abs, sum_squares

    @numba.njit
    def as_array_expressions(v):
        return np.max(np.abs(v)), np.sum(v * v)

    rng = np.random.default_rng(3)
    for n in (1, 6, 15):
        v = rng.normal(size=n) * 10.0 ** rng.uniform(-8, 3, size=n)
        top, squares = as_array_expressions(v)
        assert max_abs(v) == top
        assert sum_squares(v) == squares  # summed in order, as numba sums
        dst = np.empty(n)
        copy_into(dst, v)
        assert np.array_equal(dst, v)
    assert np.isnan(max_abs(np.array([1.0, np.nan, 2.0])))  # as np.max: NaN propagates
    assert max_abs(np.array([-3.0, np.inf])) == np.inf
