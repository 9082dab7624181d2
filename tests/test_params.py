"""Parameters: defaults, TOML loading, and clear errors for bad input."""

import math
from pathlib import Path

import pytest

from ezr import plan
from ezr.config_file import load_config
from ezr.errors import ConfigError, EzrError
from ezr.params import Config, GaitParams, PlannerParams, RobotParams

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "paper.toml"


def test_paper_example_is_the_default_setting():
    cfg = load_config(EXAMPLE)
    assert cfg == Config()
    assert cfg.gait.single_support_s == 0.4 and cfg.gait.double_support_s == 0.2
    assert cfg.gait.zmp_x_m == 0.045 and cfg.gait.zmp_y_m == 0.02
    assert cfg.planner.iamr_mode == "euler"


def test_paper_example_robot_lines_parse_when_uncommented(tmp_path):
    text = EXAMPLE.read_text()
    robot = text.split("[robot]", 1)[1]
    uncommented = "\n".join(line.removeprefix("# ") for line in robot.splitlines())
    path = tmp_path / "robot.toml"
    path.write_text("[robot]" + uncommented)
    cfg = load_config(path)
    assert cfg.robot.mass_kg == pytest.approx(Config().robot.mass_kg, rel=1e-6)
    assert cfg.robot.com_height_m == pytest.approx(Config().robot.com_height_m, abs=1e-6)


@pytest.mark.parametrize(
    ("make", "match"),
    [
        (lambda: GaitParams(single_support_s=-0.4), r"single_support_s=-0.4 must be > 0"),
        (lambda: GaitParams(double_support_s=0.0), r"double_support_s=0.0 must be > 0"),
        (lambda: GaitParams(stride_m=math.nan), r"stride_m=nan must be a finite number"),
        (lambda: GaitParams(steps=1), r"steps=1 is out of range"),
        (lambda: GaitParams(double_support_order=7), r"double_support_order=7"),
        (lambda: PlannerParams(iamr_mode="bogus"), r"iamr_mode='bogus' is not valid"),
        (lambda: RobotParams(com_height_m=0.9), r"com_height_m=0.9 is above leg reach"),
        (lambda: RobotParams(mass_kg=math.inf), r"mass_kg=inf must be a finite number"),
        (
            lambda: RobotParams(inertia_kgm2=((1, 0, 0), (0, -1, 0), (0, 0, 1))),
            r"inertia_kgm2=.* must be positive definite",
        ),
        (lambda: Config().replace(gait={"zmp_x_m": 0.2}), r"zmp_x_m=0.2 is outside the foot"),
        (lambda: Config().replace(gait={"zmp_y_m": -0.07}), r"zmp_y_m=-0.07 is outside the foot"),
        (
            lambda: Config().replace(gait={"single_support_s": 0.4005}),
            r"single_support_s=0.4005 is not a whole number of control periods",
        ),
    ],
)
def test_bad_values_name_the_parameter(make, match):
    with pytest.raises(ConfigError, match=match):
        make()


def test_config_error_is_an_ezr_error_and_a_value_error():
    assert issubclass(ConfigError, EzrError) and issubclass(ConfigError, ValueError)


def test_unreachable_stride_names_stride(default_config):
    with pytest.raises(ConfigError, match=r"stride_m=0.5 .*out of reach"):
        plan(default_config.replace(gait={"stride_m": 0.5}))


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("[gait]\nstride = 0.1\n", r"unknown parameter \[gait\] stride: valid are"),
        ("[walk]\nsteps = 3\n", r"unknown section \[walk\]"),
        ("[gait]\nsteps = 3.5\n", r"\[gait\] steps=3.5 has the wrong type: expected an integer"),
        ("[gait]\nstride_m = 'far'\n", r"\[gait\] stride_m='far' has the wrong type"),
        ("[gait]\nstride_m = nan\n", r"stride_m=nan must be a finite number"),
        ("[planner]\niamr_mode = 'none'\n", r"iamr_mode='none' is not valid"),
        ("[gait\n", r"is not valid TOML"),
    ],
)
def test_bad_toml_is_rejected(tmp_path, text, match):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=match):
        load_config(path)


def test_missing_config_file(tmp_path):
    with pytest.raises(ConfigError, match="does not exist"):
        load_config(tmp_path / "nope.toml")


def test_partial_toml_overrides_only_its_keys(tmp_path):
    path = tmp_path / "cfg.toml"
    path.write_text("[gait]\nsteps = 3\nstride_m = 0.1\n[planner]\niamr_mode = 'zero'\n")
    cfg = load_config(path)
    assert cfg.gait.steps == 3 and cfg.gait.stride_m == 0.1
    assert cfg.planner.iamr_mode == "zero"
    assert cfg.gait.single_support_s == 0.4
    assert cfg.robot == Config().robot


def test_stride_the_model_cannot_reach_names_stride(default_config):
    import dataclasses

    from ezr.errors import KinematicsError
    from ezr.pipeline import plan_pattern

    # A robot description that puts the hips too low passes the planner's geometric
    # check; the inverse kinematics of the real model then finds the knee straight.
    robot = dataclasses.replace(default_config.robot, com_above_hip_m=0.08)
    cfg = dataclasses.replace(default_config, robot=robot).replace(gait={"stride_m": 0.3})
    with pytest.raises(KinematicsError, match=r"stride_m=0.3 is out of reach .* IK failed at t="):
        plan_pattern(cfg)


def test_shooting_iterations_are_bounded():
    # A tight tolerance with a huge iteration limit would never end: refused up front.
    with pytest.raises(ConfigError, match=r"shooting_max_iter=1000000000 is out of range"):
        Config().replace(planner={"shooting_max_iter": 10**9})


@pytest.mark.parametrize(
    ("sections", "match"),
    [
        ({"nope": {}}, r"unknown section 'nope'"),
        ({"gait": 5}, r"section gait=5 must be a mapping"),
        ({"gait": {"strides": 1}}, r"unknown parameter \[gait\] strides"),
        ({"gait": {"stride_m": "far"}}, r"stride_m"),
    ],
)
def test_replace_refuses_bad_sections_with_a_config_error(sections, match):
    with pytest.raises(ConfigError, match=match):
        Config().replace(**sections)
