"""Series-elastic joints: the motor's exact step, its steady state against the spring, the
stiffness the stabilizer is told, and a walk through stiff gears close to the rigid one."""

import dataclasses

import mujoco
import numpy as np
import pytest

from ezr import Config, walk
from ezr.errors import ConfigError
from ezr.robots.model import load_model
from ezr.sim.elastic import ElasticJoints, GearTrain
from ezr.sim.perturb import Perturbation
from ezr.sim.profile import IDEAL

COMPLIANCE = 1e-4  # k = 10,000 N·m/rad


@pytest.fixture()
def motors():
    model = load_model(scene=True)
    kp = model.actuator_gainprm[:, 0].copy()
    kv = -model.actuator_biasprm[:, 2].copy()
    joints = ElasticJoints(model, COMPLIANCE, 0.001)
    return model, joints, kp, kv


def _rk4_motor(state, target, q, qd, kp, kv, k, c, inertia, h, n):
    """The motor's ODE (module docstring), the joint held at ``q`` (rate ``qd``), integrated
    by RK4 in ``n`` steps of ``h / n``."""

    def f(t, x):
        theta, rate = x
        joint = q
        acc = kp * (target - theta) - kv * rate - k * (theta - joint) - c * (rate - qd)
        return np.array([rate, acc / inertia])

    x, dt = np.array(state, float), h / n
    for i in range(n):
        t = i * dt
        k1 = f(t, x)
        k2 = f(t + dt / 2, x + dt / 2 * k1)
        k3 = f(t + dt / 2, x + dt / 2 * k2)
        k4 = f(t + dt, x + dt * k3)
        x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return x


def test_a_motor_step_is_the_exact_solution_of_its_equation(motors):
    model, joints, kp, kv = motors
    data = mujoco.MjData(model)
    rng = np.random.default_rng(0)
    data.qpos[joints.qadr] = rng.uniform(-0.3, 0.3, model.nu)
    data.qvel[joints.dofs] = rng.uniform(-1.0, 1.0, model.nu)
    joints.state[:] = rng.uniform(-0.3, 0.3, (model.nu, 2))
    before = joints.state.copy()
    target = rng.uniform(-0.3, 0.3, model.nu)
    joints(target, data)
    h, inertia = model.opt.timestep, model.dof_armature[joints.dofs]
    for j in range(model.nu):
        want = _rk4_motor(before[j], target[j], data.qpos[joints.qadr[j]],
                          data.qvel[joints.dofs[j]], kp[j], kv[j], joints.stiffness[j],
                          joints.damping[j], inertia[j], h, 2000)  # fmt: skip
        assert joints.state[j] == pytest.approx(want, rel=1e-9, abs=1e-12)


def test_the_motor_settles_where_servo_and_spring_balance(motors):
    model, joints, kp, _ = motors
    data = mujoco.MjData(model)
    q = np.linspace(-0.2, 0.2, model.nu)
    data.qpos[joints.qadr] = q
    target = q + 0.01
    joints.reset(q)
    for _ in range(20000):
        ctrl = joints(target, data)
    k = joints.stiffness
    theta = (kp * target + k * q) / (kp + k)
    assert ctrl == pytest.approx(theta, abs=1e-12)
    # The joint is pulled by k (θ − q) = kp k / (kp + k) (target − q): servo and spring in series.
    assert k * (theta - q) == pytest.approx(joints.series_kp * (target - q), rel=1e-12)
    assert model.actuator_gainprm[0, 0] == k[0]  # the actuators are the springs


def test_the_physics_step_resolves_the_motor_and_joint_on_the_spring(motors):
    model, joints, _, _ = motors
    fastest = np.max(np.sqrt(2.0 * joints.stiffness / model.dof_armature[joints.dofs]))
    assert fastest * model.opt.timestep <= 0.2 + 1e-12
    assert round(0.001 / model.opt.timestep) * model.opt.timestep == pytest.approx(0.001)


def test_rigid_gears_pass_the_targets_on():
    model = load_model(scene=True)
    gears, data = GearTrain(model, IDEAL, 0.001), mujoco.MjData(model)
    ctrl = np.linspace(0, 1, model.nu)
    gears.reset(ctrl)
    assert gears(ctrl, data) is ctrl and np.array_equal(gears.substep(data), ctrl)
    assert np.array_equal(gears.servo_kp(model), model.actuator_gainprm[:, 0])


def test_compliance_is_checked_and_not_taken_with_backlash():
    with pytest.raises(ConfigError, match="joint_compliance_rad_per_nm"):
        Perturbation(joint_compliance_rad_per_nm=-1e-4)
    with pytest.raises(ConfigError, match="joint_compliance_rad_per_nm"):
        Perturbation(joint_compliance_rad_per_nm=1e-6)  # stiffer than simulated
    with pytest.raises(ConfigError, match="vary one of the two"):
        Perturbation(joint_compliance_rad_per_nm=1e-4, backlash_rad=0.01)


@pytest.mark.slow
def test_stiff_gears_walk_close_to_rigid_ones_and_soft_ones_rock():
    config = Config().replace(gait={"steps": 10}, planner={"iamr_mode": "euler"})
    planned = walk.plan(config)

    def torso(compliance):
        result, _ = walk.simulate(
            planned.pattern, config, perturb=Perturbation(joint_compliance_rad_per_nm=compliance)
        )
        m = result.metrics()  # fmt: skip
        assert not m["fell"]
        return np.array([m["torso_roll_pp_deg"], m["torso_pitch_pp_deg"]])

    rigid = torso(0.0)
    assert np.all(np.abs(torso(2e-5) - rigid) < 0.5)  # 50,000 N·m/rad
    assert np.all(torso(1e-4) > rigid + 1.0)  # 10,000 N·m/rad: degrees more


def test_the_stabilizer_is_told_the_servo_and_spring_in_series():
    from ezr.sim.loop import _ClosedLoop

    pattern = walk.plan(Config().replace(gait={"steps": 2})).pattern
    profile = dataclasses.replace(IDEAL, name="hardware", joint_compliance_rad_per_nm=1e-4)
    loop = _ClosedLoop(pattern, None, None, profile=profile)
    kp = load_model(scene=True).actuator_gainprm[:, 0]
    assert loop.reference.servo_kp[loop.act_cols] == pytest.approx(kp * 1e4 / (kp + 1e4))
