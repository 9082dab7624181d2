"""The feasibility report: a plan against the robot's ranges, torques and ankle room."""

import subprocess
import sys

import numpy as np
import pytest

from ezr import Config, walk
from ezr.pipeline import plan_pattern
from ezr.robots.ik_protocol import MIN_KNEE_RAD
from ezr.sim.feasibility import feasibility


@pytest.fixture(scope="module")
def planned():
    config = Config().replace(gait={"steps": 4}, planner={"iamr_mode": "multibody"})
    models = walk.models("mari3")
    return plan_pattern(config, model=models.planning), models


def test_the_default_plan_is_within_every_limit_and_every_check_is_made(planned):
    pattern, models = planned
    report = feasibility(pattern, models.planning)
    kinds = {f.kind for f in report.findings}
    assert kinds == {"range", "speed", "torque", "zmp_room", "knee"}
    assert not report.problems
    assert "within every limit" in report.summary()
    torques = [f for f in report.findings if f.kind == "torque"]
    assert len(torques) == 13  # every joint with a servo: the legs and the waist
    # The standing robot's knees carry its weight: a torque well above zero.
    knee = next(f for f in torques if f.name == "right_knee")
    assert 5.0 < abs(knee.value) < knee.limit


def test_the_knees_margin_to_the_straight_leg_is_reported_and_shrinks_with_the_stride(planned):
    # The report gives each knee's straightest bend against the straight knee (0 rad, the
    # least the IK accepts); a long stride straightens the trailing knee in double
    # support, toward it.
    pattern, models = planned
    knees = {f.name: f for f in feasibility(pattern, models.planning).findings if f.kind == "knee"}
    assert set(knees) == {"left_knee", "right_knee"}
    for f in knees.values():
        column = [str(n) for n in pattern.joint_names].index(f.name)
        assert f.value == pytest.approx(pattern.q[:, column].min())
        assert f.limit == MIN_KNEE_RAD == 0.0 and f.margin == pytest.approx(f.value)
    long = plan_pattern(
        Config().replace(gait={"steps": 4, "stride_m": 0.22, "single_support_s": 0.25,
                               "double_support_s": 0.1}),
        model=models.planning,
    )  # fmt: skip
    tight = feasibility(long, models.planning).tightest("knee")
    assert 0.0 < tight.margin < min(f.margin for f in knees.values()) - 0.2
    assert "tightest knee" in feasibility(pattern, models.planning).summary()


def test_a_torque_past_an_actuators_limit_is_named_with_its_joint_and_time(planned):
    pattern, models = planned
    model = models.planning.__copy__()
    knee = model.actuator("right_knee").id
    model.actuator_forcerange[knee] = [-2.0, 2.0]
    model.actuator_forcelimited[knee] = 1
    report = feasibility(pattern, model)
    problem = next(f for f in report.problems if f.kind == "torque")
    assert problem.name == "right_knee" and problem.limit == 2.0 and problem.margin < 0
    assert "right_knee" in report.summary() and "problems" in report.summary()


def test_a_range_too_narrow_for_the_plan_is_a_problem(planned):
    pattern, models = planned
    model = models.planning.__copy__()
    joint = model.joint("left_hip_pitch").id
    column = list(np.asarray(pattern.joint_names)).index("left_hip_pitch")
    q = pattern.q[:, column]
    model.jnt_range[joint] = [q.min() + 0.01, q.max()]
    model.jnt_limited[joint] = 1
    problem = next(f for f in feasibility(pattern, model).problems if f.kind == "range")
    assert problem.name == "left_hip_pitch" and problem.margin == pytest.approx(-0.01, abs=1e-9)


def test_ezr_robots_check_prints_the_report():
    run = subprocess.run([sys.executable, "-m", "ezr.cli", "robots", "check", "mari3"],
                         capture_output=True, text=True, timeout=600)  # fmt: skip
    assert run.returncode == 0, run.stderr
    assert "feasibility of the plan on mari3: within every limit" in run.stdout
    bad = subprocess.run([sys.executable, "-m", "ezr.cli", "robots", "check"],
                         capture_output=True, text=True, timeout=600)  # fmt: skip
    assert bad.returncode == 2 and "needs a robot" in bad.stderr


@pytest.mark.slow
def test_the_simulation_reports_the_joint_longest_at_its_torque_limit(planned):
    pattern, models = planned
    scene = models.scene.__copy__()
    for side in ("left", "right"):
        a = scene.actuator(f"{side}_ankle_pitch").id
        scene.actuator_forcerange[a] = [-3.0, 3.0]
        scene.actuator_forcelimited[a] = 1
    from ezr.sim.simulate import simulate

    result = simulate(pattern, model=scene)
    m = result.metrics()
    assert m["torque_saturated_ratio"] > 0.1
    assert m["torque_saturated_joint"] in ("left_ankle_pitch", "right_ankle_pitch")
    plain = simulate(pattern, model=models.scene).metrics()
    assert plain["torque_saturated_ratio"] < m["torque_saturated_ratio"]


def test_a_urdf_robots_speeds_are_read_against_its_urdf_velocity_limits():
    from ezr.robots.urdf import velocity_limits

    limits = velocity_limits("talos")
    assert limits["leg_right_4_joint"] == pytest.approx(7.0)
    assert velocity_limits("mari3") == {}  # an MJCF model: MuJoCo keeps no speed limit
