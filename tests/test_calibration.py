"""The CoM calibration of the first double support: its arithmetic, its model, its measure."""

from __future__ import annotations

import dataclasses
import types

import mujoco
import numpy as np
import pytest

from ezr import walk
from ezr.control.calibration import SETTLE_S, ComCalibration
from ezr.control.estimator import Estimate
from ezr.errors import SimulationError
from ezr.robots import get_robot
from ezr.sim.loop import simulated_model
from ezr.sim.profile import HARDWARE, IDEAL
from ezr.sim.simulate import simulate

DT = 0.001
Z, G = 0.6, 9.81


def _reference(double_support_s: float) -> types.SimpleNamespace:
    t = DT * np.arange(3000)
    support = np.where(t < double_support_s, 0, 2)
    return types.SimpleNamespace(t=t, support=support, gravity=G)


def test_it_measures_the_offset_of_a_pendulum_that_accelerates() -> None:
    # A CoM accelerating at a constant a whose floor ZMP is c + δ − (z/g) a: δ back.
    ref, delta, acc = _reference(1.5), np.array([0.004, -0.003]), np.array([0.2, -0.3])
    cal = ComCalibration(ref, 0.8, Z)  # type: ignore[arg-type]
    est = Estimate()
    est.contact[:] = True
    ended = []
    for k in range(1200):
        t = k * DT
        est.com[:2] = 0.5 * acc * t * t
        est.com_vel[:] = acc * t
        est.zmp[:] = est.com[:2] + delta - (Z / G) * acc
        ended.append(cal(k, est))
    assert ended.count(True) == 1 and ended.index(True) == round((SETTLE_S + 0.8) / DT) - 1
    np.testing.assert_allclose(cal.offset, delta, atol=1e-6)


def test_ticks_off_one_foot_leave_both_the_mean_and_its_acceleration() -> None:
    # The pendulum leans hard onto one foot for 0.1 s of the window (the other unloaded,
    # its ZMP the loaded foot's alone): those ticks leave the mean of p − c and the mean
    # c̈ alike, which is then each run's change of velocity over its length.
    ref, delta = _reference(1.5), np.array([0.004, -0.003])
    quiet, lean = np.array([0.2, -0.3]), np.array([0.2, 1.5])
    cal = ComCalibration(ref, 0.7, Z)  # type: ignore[arg-type]
    est = Estimate()
    vel, com = np.zeros(2), np.zeros(2)
    for k in range(1000):
        off = 500 <= k < 600
        acc = lean if off else quiet
        est.contact[:] = (True, not off)
        est.com[:2], est.com_vel[:] = com, vel
        est.zmp[:] = com + delta - (Z / G) * acc + (np.array([0.0, 0.05]) if off else 0.0)
        cal(k, est)
        com, vel = com + vel * DT, vel + acc * DT
    assert cal.done
    np.testing.assert_allclose(cal.offset, delta, atol=1e-9)


def test_a_window_past_the_first_double_support_is_refused() -> None:
    with pytest.raises(SimulationError, match=r"com_calibration_s=0\.9 .* at most 0\.800 s"):
        ComCalibration(_reference(1.0), 0.9, Z)  # type: ignore[arg-type]


def test_the_calibrated_model_moves_the_whole_robots_com_by_the_offset() -> None:
    model = walk.models("g1").planning
    cal = ComCalibration(_reference(1.5), 0.5, Z)  # type: ignore[arg-type]
    cal.offset = np.array([0.004, -0.003])
    data = mujoco.MjData(model)
    rng = np.random.default_rng(0)
    data.qpos[3:7] = [np.cos(0.2), 0.0, 0.0, np.sin(0.2)]  # turned 0.4 rad
    data.qpos[7:] = 0.1 * rng.standard_normal(model.nq - 7)
    mujoco.mj_forward(model, data)
    root = int(model.jnt_bodyid[0])
    moved = cal.calibrated(model, data.xmat[root])
    moved_data = mujoco.MjData(moved)
    moved_data.qpos[:] = data.qpos
    mujoco.mj_forward(moved, moved_data)
    shift = moved_data.subtree_com[0] - data.subtree_com[0]
    np.testing.assert_allclose(shift, [0.004, -0.003, 0.0], atol=1e-12)
    assert model.body_ipos[root].tolist() != moved.body_ipos[root].tolist()  # a copy


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_in_a_walk_it_measures_the_links_com_errors(seed: int) -> None:
    # The G1 whose links' masses and CoMs are off (the hardware profile's draws, no noise):
    # the offset measured in its first double support is the true one at its posture.
    models = walk.models("g1")
    config = (
        get_robot("g1")
        .config()
        .replace(gait={"steps": 2}, planner={"iamr_mode": "multibody"}, stabilizer={"type": "dcm"})
    )
    profile = dataclasses.replace(
        IDEAL, name="hardware", com_error=HARDWARE.com_error, mass_error=HARDWARE.mass_error
    )
    stabilizer = walk.make_stabilizer(config, models)
    result = simulate(walk.plan(config, models).pattern, model=models.scene,
                      stabilizer=stabilizer, profile=profile, seed=seed)  # fmt: skip
    true = simulated_model(models.planning, profile, np.random.default_rng(seed))
    com = []
    for m in (models.planning, true):
        data = mujoco.MjData(m)
        data.qpos[:] = result.qpos[550]  # mid-window
        mujoco.mj_forward(m, data)
        com.append(data.subtree_com[0, :2].copy())
    delta = com[1] - com[0]
    assert np.linalg.norm(delta) > 1e-3  # there is something to measure
    np.testing.assert_allclose(stabilizer._calibration.offset, delta, atol=5e-4)
    assert stabilizer.model is models.planning  # the calibrated copy is the torques' only
