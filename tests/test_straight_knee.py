"""The CoM-based IKs at and near the straight knee, the leg's singular posture, and past reach.

Targets are the forward kinematics of postures whose right knee is bent ``bend`` rad (the
left one 0.4 rad, the soles level): every IK must solve them, FK(IK(x)) = x, with no knee
hyperextended; a target lifted past the straight leg is refused naming the distance left.
"""

from __future__ import annotations

import re

import mujoco
import numpy as np
import pytest

from ezr.errors import KinematicsError
from ezr.robots.ik import CoMIK, expand_heuristic
from ezr.robots.leg_ik import make_ik
from ezr.robots.model import load_model
from ezr.robots.registry import get_robot

BENDS = (0.03, 0.01, 1e-3, 0.0)
LEFT_BEND = 0.4


@pytest.fixture(scope="module")
def mari3() -> CoMIK:
    return CoMIK(load_model(scene=False))


def _heuristic_q6(bend: float) -> np.ndarray:
    """``Q`` with the right knee bent ``bend`` (hip and ankle pitch −bend/2 each)."""
    return np.array([0.05, -bend / 2, -bend / 2, 0.05, -LEFT_BEND / 2, -LEFT_BEND / 2])


@pytest.mark.parametrize("bend", BENDS)
def test_the_heuristic_ik_solves_a_knee_at_and_near_straight(mari3: CoMIK, bend: float) -> None:
    p_cr, p_lr = mari3.fk(expand_heuristic(_heuristic_q6(bend)))
    q, _ = mari3.solve(p_cr, p_lr)
    got_cr, got_lr = mari3.fk(q)
    np.testing.assert_allclose(np.r_[got_cr, got_lr], np.r_[p_cr, p_lr], atol=1e-9)
    right_knee, left_knee = q[3], q[9]
    # The leg's length is second order in the bend at the straight knee: the target
    # fixes a bend near it only loosely (0.0018 rad found for the straight one).
    assert right_knee >= 0.0 and right_knee == pytest.approx(bend, abs=5e-3)
    assert left_knee == pytest.approx(LEFT_BEND, abs=1e-4)


def test_past_the_straight_leg_the_heuristic_ik_names_the_distance_left(mari3: CoMIK) -> None:
    p_cr, p_lr = mari3.fk(expand_heuristic(_heuristic_q6(0.0)))
    for lift in (1e-4, 1e-3, 1e-2):
        with pytest.raises(KinematicsError, match="out of the legs' reach") as caught:
            mari3.solve(p_cr + np.array([0.0, 0.0, lift]), p_lr)
        message = str(caught.value)
        left_mm = float(re.search(r"leave it ([0-9.e-]+) mm away", message).group(1))
        # The closest posture (a straight leg) is nearly as far as the lift, never further.
        assert 0.8 * lift < left_mm * 1e-3 <= lift
        right_knee = float(re.search(r"right and left knee bent ([0-9.e-]+)", message).group(1))
        assert right_knee < 0.01  # straight, to the flatness of the length at it


def test_the_multibody_step_from_a_straight_knee_is_damped_and_closes_in(mari3: CoMIK) -> None:
    # A Newton step from a guess at the straight knee, where the Jacobian is singular:
    # the damped step moves toward the target instead of failing.
    straight = expand_heuristic(_heuristic_q6(0.0))
    target_q = expand_heuristic(_heuristic_q6(0.05))
    com, right, left = mari3.com_and_soles(target_q)
    base = np.array([0.0, 0.0, 0.6])
    targets = [np.atleast_2d(v + base) for v in (com, left, right)]
    result, before = mari3.newton_step([0.0], *targets, q_guess=straight[None, :])
    p_cr, p_lr = mari3.fk(result.q[0])
    after = np.max(np.abs(np.r_[p_cr - (com - right), p_lr - (left - right)]))
    assert after < before[0]


def _leg_targets(name: str, bend: float, lift: float = 0.0):  # type: ignore[no-untyped-def]
    model = load_model(scene=False, robot=name)
    robot = get_robot(name)
    data = mujoco.MjData(model)
    data.qpos[:] = model.key_qpos[model.key(robot.stand_key).id]
    for side, knee in (("right", bend), ("left", LEFT_BEND)):
        # hip yaw, roll, pitch, knee, ankle pitch, ankle roll: the sole stays level
        for joint, angle in zip(robot.leg_joints[side], (0, 0, -knee / 2, knee, -knee / 2, 0),
                                strict=True):  # fmt: skip
            data.qpos[model.jnt_qposadr[model.joint(joint).id]] = angle
    mujoco.mj_kinematics(model, data)
    mujoco.mj_comPos(model, data)
    com = data.subtree_com[0] + [0.0, 0.0, lift]
    soles = [data.site_xpos[model.site(robot.sole_sites[s]).id].copy() for s in ("left", "right")]
    return model, robot, com, soles


@pytest.mark.parametrize("name", ["g1", "talos"])
@pytest.mark.parametrize("bend", BENDS)
def test_the_leg_ik_solves_a_knee_at_and_near_straight(name: str, bend: float) -> None:
    model, robot, com, (left, right) = _leg_targets(name, bend)
    ik = make_ik(model, name)
    result = ik.solve_pattern(np.zeros(1), com[None], left[None], right[None])
    data = mujoco.MjData(model)
    data.qpos[:] = model.key_qpos[model.key(robot.stand_key).id]
    columns = [model.jnt_qposadr[model.joint(j).id] for j in robot.joint_names]
    data.qpos[0:7] = np.r_[result.base_pos[0], result.base_quat[0]]
    data.qpos[columns] = result.q[0]
    mujoco.mj_kinematics(model, data)
    mujoco.mj_comPos(model, data)
    np.testing.assert_allclose(data.subtree_com[0], com, atol=1e-8)
    for side, target in (("left", left), ("right", right)):
        np.testing.assert_allclose(data.site_xpos[model.site(robot.sole_sites[side]).id],
                                   target, atol=1e-8)  # fmt: skip
    knees = [list(robot.joint_names).index(robot.leg_joints[s][3]) for s in ("right", "left")]
    assert np.all(result.q[0, knees] > -1e-9)  # none hyperextended


@pytest.mark.parametrize("name", ["g1", "talos"])
def test_past_the_straight_leg_the_leg_ik_names_the_residual_left(name: str) -> None:
    model, _, com, (left, right) = _leg_targets(name, 0.0, lift=1e-3)
    ik = make_ik(model, name)
    reach = r"Levenberg-Marquardt .* out of the legs' reach"
    with pytest.raises(KinematicsError, match=reach) as caught:
        ik.solve_pattern(np.zeros(1), com[None], left[None], right[None])
    left_over = float(re.search(r"residual of ([0-9.e-]+)", str(caught.value)).group(1))
    assert 0.0 < left_over <= 1e-3


def _counted(monkeypatch: pytest.MonkeyPatch, module: object, name: str) -> list[object]:
    """The calls of ``module.name`` from now on (the function still runs)."""
    calls: list[object] = []
    function = getattr(module, name)

    def counted(*args):  # type: ignore[no-untyped-def]
        calls.append(args)
        return function(*args)

    monkeypatch.setattr(module, name, counted)
    return calls


def test_a_series_whose_samples_need_the_fallback_is_one_series_with_it_inside(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    # Two Newton-Raphson iterations leave the first samples unsolved: Levenberg-Marquardt
    # (compiled apart, run from the series' driver) solves them and the series goes on
    # from them, by Newton-Raphson again where two iterations do.
    from ezr.robots import ik_damped

    ik = CoMIK(load_model(scene=False), max_iter=2)
    calls = _counted(monkeypatch, ik_damped, "_damped_sample")
    bends = np.linspace(0.4, 0.05, 8)
    targets = np.zeros((len(bends), 10))
    for k, bend in enumerate(bends):
        targets[k, :3], targets[k, 3:6] = ik.fk(expand_heuristic(_heuristic_q6(bend)))
    start = ik._start(None)
    q6, iters, _ = ik._run(targets, start, np.arange(len(bends)) * 1e-3, True)
    assert len(calls) == 2 and iters.max() > 2  # the fallback ran, twice
    for k, q in enumerate(q6):  # FK(IK(x)) = x at every sample, the fallback's included
        got_cr, got_lr = ik.fk(expand_heuristic(q))
        np.testing.assert_allclose(np.r_[got_cr, got_lr], targets[k, :6], atol=1e-9)
    # Each sample solved alone from the samples before it gives the series' row, bit for bit.
    for k in range(len(bends)):
        alone, _, _ = ik._run(targets[k : k + 1], start, None, True, None, q6[max(k - 2, 0) : k])
        assert np.array_equal(alone[0], q6[k])


@pytest.mark.parametrize("name", ["g1", "talos"])
def test_a_leg_ik_series_whose_samples_need_the_fallback_goes_on_from_them(
    name: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    from ezr.robots import leg_ik_solve
    from ezr.robots.leg_ik import LegIK

    calls = _counted(monkeypatch, leg_ik_solve, "_damped_sample")
    samples = [_leg_targets(name, bend) for bend in np.linspace(0.6, 0.05, 6)]
    model, robot = samples[0][0], samples[0][1]
    ik = LegIK(model, robot, max_iter=2)
    com = np.array([s[2] for s in samples])
    left, right = np.array([s[3][0] for s in samples]), np.array([s[3][1] for s in samples])
    targets, _ = ik._targets(com, left, right)
    p0, q0 = ik._pelvis_under(targets[0, 0:3]), ik.q_stand[7:].copy()
    t = np.arange(len(samples)) * 1e-3
    p, q, iters = ik._solve(targets, p0, q0, ik._no_guess_p, ik._no_guess_q, t)
    assert calls and iters.max() > 2  # the fallback ran
    result = ik._assemble(t, p, q, iters, None)
    data = mujoco.MjData(model)
    columns = [model.jnt_qposadr[model.joint(j).id] for j in robot.joint_names]
    for k in range(len(samples)):  # FK(IK(x)) = x at every sample, the fallback's included
        data.qpos[0:7] = np.r_[result.base_pos[k], result.base_quat[k]]
        data.qpos[columns] = result.q[k]
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        np.testing.assert_allclose(data.subtree_com[0], com[k], atol=1e-8)
    # Each sample solved alone from the sample before gives the series' row, bit for bit.
    for k in range(1, len(samples)):
        p_k, q_k, _ = ik._solve(targets[k : k + 1], p[k - 1], q[k - 1], ik._no_guess_p,
                                ik._no_guess_q, t[k : k + 1])  # fmt: skip
        assert np.array_equal(p_k[0], p[k]) and np.array_equal(q_k[0], q[k])
