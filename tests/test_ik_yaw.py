"""The IKs on turning targets: the pelvis and each sole at its own yaw.

FK(IK(x)) = x in MuJoCo for the heuristic IK (MARI-3) and the generic leg IK (G1,
Talos); a turned pattern is the straight one rotated; the Jacobians with yaw against
finite differences and MuJoCo; no yaw and a zero yaw give the same results, bit for bit.
"""

from __future__ import annotations

from functools import cache

import mujoco
import numpy as np
import pytest

from ezr.errors import KinematicsError
from ezr.robots import get_robot
from ezr.robots.heading import Heading
from ezr.robots.ik import HEURISTIC_MAP, CoMIK, expand_heuristic
from ezr.robots.ik_protocol import yaw_quats
from ezr.robots.leg_ik import LegIK, make_ik
from ezr.robots.leg_ik_kernel import residual_jacobian
from ezr.robots.model import load_model

ROBOTS = ("mari3", "g1", "talos")
#: FK(IK(x)) against the targets in MuJoCo: positions [m] and angles [rad].
POS_TOL_M = 1e-8
ANGLE_TOL_RAD = 1e-8
#: A turned pattern against the straight one rotated [rad, m].
TURNED_TOL = 1e-10
#: Toe-out of each sole from the pelvis heading [rad].
TOE_OUT_RAD = 0.2
FD_STEP = 1e-7


@cache
def _robot(name: str) -> tuple[mujoco.MjModel, object, CoMIK | LegIK]:
    model = load_model(robot=name)
    ik = make_ik(model, name)
    assert isinstance(ik, CoMIK if name == "mari3" else LegIK)
    return model, get_robot(name), ik


def _stand(model: mujoco.MjModel, robot) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """The standing posture's CoM and soles relative to the pelvis [m]."""
    data = mujoco.MjData(model)
    data.qpos[:] = model.key(robot.stand_key).qpos
    mujoco.mj_kinematics(model, data)
    mujoco.mj_comPos(model, data)
    base = data.qpos[:3].copy()
    soles = {side: data.site(robot.sole_sites[side]).xpos - base for side in ("left", "right")}
    return data.subtree_com[0] - base, soles


def _turning(name: str, n: int = 200, psi0: float = 2.9, turn: float = 0.8):
    """A turning motion: the pelvis yaw sweeps past π, the soles toe out by 0.2 rad.

    In the pelvis heading frame the CoM sways over the feet and dips 1 cm, the left
    sole steps forward and lifts; the whole moves along a line in the world.

    Returns ``t, com, left, right`` (world) [m] and ``yaw`` (N, 3) [rad].
    """
    model, robot, _ = _robot(name)
    com0, soles = _stand(model, robot)
    t = np.linspace(0.0, 1.0, n)
    psi = psi0 + turn * t
    yaw = np.column_stack([psi, psi + TOE_OUT_RAD, psi - TOE_OUT_RAD])
    com = np.tile(com0, (n, 1))
    com[:, 1] += 0.3 * soles["left"][1] * np.sin(np.pi * t)
    com[:, 2] -= 0.01
    left = np.tile(soles["left"], (n, 1))
    left[:, 0] += 0.03 * np.sin(np.pi * t)
    left[:, 2] += 0.02 * np.sin(np.pi * t) ** 2
    right = np.tile(soles["right"], (n, 1))
    heading, drift = Heading(psi), np.column_stack([0.1 * t, 0.05 * t, 0.0 * t])
    com, left, right = (heading.to_world(a) + drift for a in (com, left, right))
    return t, com, left, right, yaw


def _wrapped(angle: float) -> float:
    return (angle + np.pi) % (2.0 * np.pi) - np.pi


def _check_in_mujoco(name, q, base_pos, base_quat, com, left, right, yaw) -> None:
    """MuJoCo's FK of each sample puts the CoM and soles on their targets, soles level."""
    model, robot, _ = _robot(name)
    adr = [model.jnt_qposadr[model.joint(j).id] for j in robot.joint_names]
    data = mujoco.MjData(model)
    data.qpos[:] = model.key(robot.stand_key).qpos
    pelvis = model.body(1).id
    for k in range(q.shape[0]):
        data.qpos[0:3], data.qpos[3:7], data.qpos[adr] = base_pos[k], base_quat[k], q[k]
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        assert np.abs(data.subtree_com[0] - com[k]).max() < POS_TOL_M, k
        rot = data.xmat[pelvis].reshape(3, 3)  # upright, at the pelvis yaw
        assert np.abs(rot[:, 2] - [0.0, 0.0, 1.0]).max() < ANGLE_TOL_RAD, k
        assert abs(_wrapped(np.arctan2(rot[1, 0], rot[0, 0]) - yaw[k, 0])) < ANGLE_TOL_RAD, k
        for side, target, sole_yaw in (("left", left, yaw[k, 1]), ("right", right, yaw[k, 2])):
            site = data.site(robot.sole_sites[side])
            rot = site.xmat.reshape(3, 3)
            assert np.abs(site.xpos - target[k]).max() < POS_TOL_M, (k, side)
            assert np.abs(rot[:, 2] - [0.0, 0.0, 1.0]).max() < ANGLE_TOL_RAD, (k, side)
            turned = np.arctan2(rot[1, 0], rot[0, 0])
            assert abs(_wrapped(turned - sole_yaw)) < ANGLE_TOL_RAD, (k, side)


@pytest.mark.parametrize("name", ROBOTS)
def test_fk_of_ik_on_turning_targets(name: str) -> None:
    _, _, ik = _robot(name)
    t, com, left, right, yaw = _turning(name)
    result = ik.solve_pattern(t, com, left, right, yaw=yaw)
    assert result.iterations.max() <= 6
    np.testing.assert_allclose(result.base_quat, yaw_quats(yaw[:, 0]), rtol=0, atol=1e-15)
    _check_in_mujoco(name, result.q, result.base_pos, result.base_quat, com, left, right, yaw)


@pytest.mark.parametrize("name", ROBOTS)
@pytest.mark.parametrize("alpha", [1.1, -2.5])
def test_turned_pattern_is_the_straight_one_rotated(name: str, alpha: float) -> None:
    """The same targets relative to the pelvis give the same joint angles at any heading."""
    _, _, ik = _robot(name)
    t, com, left, right, yaw = _turning(name, psi0=0.0, turn=0.0)  # pelvis facing +x
    straight = ik.solve_pattern(t, com, left, right, yaw=yaw)
    turn = Heading(np.full(t.shape, alpha))
    turned = ik.solve_pattern(t, *(turn.to_world(a) for a in (com, left, right)),
                              yaw=yaw + alpha)  # fmt: skip
    np.testing.assert_allclose(turned.q, straight.q, rtol=0, atol=TURNED_TOL)
    np.testing.assert_allclose(turned.base_pos, turn.to_world(straight.base_pos), rtol=0,
                               atol=TURNED_TOL)  # fmt: skip
    np.testing.assert_allclose(turned.base_quat, yaw_quats(yaw[:, 0] + alpha), atol=1e-15)


@pytest.mark.parametrize("name", ROBOTS)
def test_no_yaw_and_a_zero_yaw_give_the_same_motion_bit_for_bit(name: str) -> None:
    _, _, ik = _robot(name)
    t, com, left, right, yaw = _turning(name, psi0=0.0, turn=0.0)
    yaw = np.zeros_like(yaw)  # straight: soles and pelvis facing +x
    plain = ik.solve_pattern(t, com, left, right)
    zero = ik.solve_pattern(t, com, left, right, yaw=yaw)
    guess = plain.q + 1e-4 * np.cos(np.arange(plain.q.size)).reshape(plain.q.shape)
    steps = [ik.newton_step(t, com, left, right, guess, plain.base_pos + 1e-4, yaw=y)
             for y in (None, yaw)]  # fmt: skip
    for a, b in ((plain, zero), (steps[0][0], steps[1][0])):
        for field in ("q", "base_pos", "base_quat", "iterations"):
            assert np.array_equal(getattr(a, field), getattr(b, field)), field
    assert np.array_equal(steps[0][1], steps[1][1])
    assert np.array_equal(plain.base_quat[:, 0], np.ones(len(t)))
    for k in (0, len(t) // 2):
        args = (com[k], left[k], right[k], guess[k], plain.base_pos[k])
        for a, b in zip(ik.solve_sample(*args), ik.solve_sample(*args, yaw=yaw[k]), strict=True):
            assert np.array_equal(a, b)


@pytest.mark.parametrize("name", ROBOTS)
def test_solve_sample_and_newton_step_with_yaw(name: str) -> None:
    """The online solve and the Newton step turn the pelvis guess and the targets alike."""
    _, robot, ik = _robot(name)
    t, com, left, right, yaw = _turning(name, n=40)
    exact = ik.solve_pattern(t, com, left, right, yaw=yaw)
    rng = np.random.default_rng(24)
    legs = {*robot.leg_joints["left"], *robot.leg_joints["right"]}
    in_legs = np.array([j in legs for j in robot.joint_names])  # the IK's unknowns
    guess = exact.q + in_legs * rng.normal(0.0, 1e-4, exact.q.shape)
    base_guess = exact.base_pos + rng.normal(0.0, 1e-4, exact.base_pos.shape)
    stepped, residual = ik.newton_step(t, com, left, right, guess, base_guess, yaw=yaw)
    assert 1e-6 < residual.max() < 1e-2  # the guesses were off
    np.testing.assert_allclose(stepped.q, exact.q, rtol=0, atol=1e-6)  # second order
    np.testing.assert_allclose(stepped.base_quat, exact.base_quat, rtol=0, atol=0)
    samples = [ik.solve_sample(com[k], left[k], right[k], guess[k], base_guess[k], yaw=yaw[k])
               for k in range(len(t))]  # fmt: skip
    q = np.array([s[0] for s in samples])
    base = np.array([s[1] for s in samples])
    np.testing.assert_allclose(q, exact.q, rtol=0, atol=1e-8)
    _check_in_mujoco(name, q, base, exact.base_quat, com, left, right, yaw)


def test_comik_jacobian_with_hip_yaws_matches_finite_differences_and_mujoco() -> None:
    model, _, ik = _robot("mari3")
    assert isinstance(ik, CoMIK)
    rng = np.random.default_rng(7)
    for _ in range(5):
        q6 = np.array([0.05, -0.5, -0.3, -0.08, -0.4, -0.45]) + rng.normal(0.0, 0.05, 6)
        hip_yaw = rng.uniform(-0.5, 0.5, 2)
        jac = ik.jacobian(q6, hip_yaw)
        fd = np.zeros((6, 6))
        for c in range(6):
            dq = np.zeros(6)
            dq[c] = 1e-6
            plus = np.concatenate(ik.fk(expand_heuristic(q6 + dq, hip_yaw)))
            minus = np.concatenate(ik.fk(expand_heuristic(q6 - dq, hip_yaw)))
            fd[:, c] = (plus - minus) / 2e-6
        np.testing.assert_allclose(jac, fd, rtol=1e-5, atol=1e-8)
        data = mujoco.MjData(model)
        data.qpos[:7] = [0, 0, 0, 1, 0, 0, 0]
        data.qpos[7:] = expand_heuristic(q6, hip_yaw)
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        jc, jr, jl = (np.zeros((3, model.nv)) for _ in range(3))
        mujoco.mj_jacSubtreeCom(model, data, jc, 1)
        mujoco.mj_jacSite(model, data, jr, None, model.site("right_sole").id)
        mujoco.mj_jacSite(model, data, jl, None, model.site("left_sole").id)
        expected = np.vstack([jc - jr, jl - jr])[:, 6:] @ HEURISTIC_MAP
        np.testing.assert_allclose(jac, expected, atol=1e-12)


@pytest.mark.parametrize("name", ["g1", "talos"])
def test_leg_jacobian_with_turned_soles_matches_finite_differences(name: str) -> None:
    """Exact at the solution, where the sole's error rotation is the identity."""
    _, _, ik = _robot(name)
    assert isinstance(ik, LegIK)
    _, com, left, right, yaw = _turning(name, n=5)
    k = slice(3, 4)
    targets, heading = ik._targets(com[k], left[k], right[k], yaw[k])
    assert heading is not None and abs(targets[0, 8]) > 0.1 and abs(targets[0, 14]) > 0.1
    q0 = ik.q_stand[7:].copy()
    p, q, _ = ik._solve(targets, ik._pelvis_under(targets[0, :3]), q0, ik._no_guess_p,
                        ik._no_guess_q, None)  # fmt: skip
    p, q, target = p[0], q[0], targets[0]
    res, jac = residual_jacobian(p, q, target, ik._legs, ik._tree)
    assert np.abs(res).max() < ik.tol_m
    fd = np.zeros((15, 15))
    for c in range(15):
        dp, dq = p.copy(), q.copy()
        mp, mq = p.copy(), q.copy()
        if c < 3:
            dp[c] += FD_STEP
            mp[c] -= FD_STEP
        else:
            dq[ik._legs[c - 3]] += FD_STEP
            mq[ik._legs[c - 3]] -= FD_STEP
        plus, _ = residual_jacobian(dp, dq, target, ik._legs, ik._tree)
        minus, _ = residual_jacobian(mp, mq, target, ik._legs, ik._tree)
        fd[:, c] = (plus - minus) / (2 * FD_STEP)
    np.testing.assert_allclose(jac, fd, rtol=0, atol=1e-7)
    qpos = ik.q_stand.copy()  # and MuJoCo's own residual and Jacobian there
    qpos[0:3], qpos[3:7], qpos[7:] = p, [1.0, 0.0, 0.0, 0.0], q
    res_mj, jac_mj = ik._residual(qpos, target, True)
    np.testing.assert_allclose(res, res_mj, rtol=0, atol=1e-12)
    np.testing.assert_allclose(jac, jac_mj, rtol=0, atol=1e-12)


@pytest.mark.parametrize("name", ["mari3", "g1"])
def test_a_yaw_of_the_wrong_shape_is_reported(name: str) -> None:
    _, _, ik = _robot(name)
    t, com, left, right, _ = _turning(name, n=4)
    with pytest.raises(KinematicsError, match=r"yaw has shape \(4,\): expected \(4, 3\)"):
        ik.solve_pattern(t, com, left, right, yaw=np.zeros(4))
    with pytest.raises(KinematicsError, match=r"yaw contains non-finite values"):
        ik.solve_pattern(t, com, left, right, yaw=np.full((4, 3), np.nan))


@pytest.mark.parametrize("name", ROBOTS)
@pytest.mark.parametrize("turned", [False, True])
def test_a_series_solved_a_stretch_at_a_time_is_the_whole_solve_bit_for_bit(name, turned):
    """Stretches of 1, 2 and 57 samples, an empty one, and the rest: each warm-started
    from the samples before it (MARI-3's two, extrapolated) as the whole solve is."""
    _, _, ik = _robot(name)
    t, com, left, right, yaw = _turning(name)
    yaw = yaw if turned else None
    whole = ik.solve_pattern(t, com, left, right, yaw=yaw)
    series = ik.series(t, com, left, right, yaw=yaw)
    parts = [series.solve(stop) for stop in (1, 3, 60, 60, 10**6)]
    assert series.done == series.n == len(t) and [len(p.t) for p in parts] == [1, 2, 57, 0, 140]
    for field in ("q", "base_pos", "base_quat", "iterations"):
        joined = np.concatenate([getattr(p, field) for p in parts])
        assert np.array_equal(joined, getattr(whole, field)), field
