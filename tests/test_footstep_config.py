"""``[footsteps]``: its parameters, the robots' scaled step limits, TOML files and the CLI."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

import ezr.robots as robots
from ezr.cli import main
from ezr.cli.commands import _config
from ezr.cli.parser import build_parser
from ezr.config_file import config_from_dict, load_config
from ezr.errors import ConfigError
from ezr.params import Config, FootstepsParams, RobotParams, StepLimits, scaled_limits
from ezr.planning.footstep_plan import footstep_plan

BAD_LIST = (
    "foot,x_m,y_m,yaw_deg\nleft,0,0.08,0\nright,0,-0.08,0\nleft,0.08,0.08,0\nleft,0.1,0.08,0\n"
)
GOOD_LIST = (
    "foot,x_m,y_m,yaw_deg\nleft,0,0.08,0\nright,0,-0.08,0\nleft,0.08,0.08,0\nright,0.08,-0.08,0\n"
)


def test_the_defaults_walk_straight_with_mari3s_limits():
    f = Config().footsteps
    assert f.walk == "straight" and f.file == ""
    assert f.limits == StepLimits() == scaled_limits(RobotParams())
    assert f.with_limits(StepLimits(max_yaw_deg=20.0)).max_yaw_deg == 20.0
    assert Config().to_dict()["footsteps"] == dataclasses.asdict(f)


@pytest.mark.parametrize(
    ("values", "match"),
    [
        ({"walk": "zigzag"}, r"\[footsteps\] walk='zigzag' is not valid: use one of straight, arc"),
        ({"direction": "up"}, r"\[footsteps\] direction='up' is not valid: use one of right, left"),
        ({"walk": "file"}, r"walk='file' needs file: the path of a footstep list"),
        ({"walk": "arc", "file": "a.csv"}, r"file='a.csv' is given but walk='arc'"),
        ({"radius_m": 0.0}, r"radius_m=0.0 must be > 0"),
        ({"turn_deg": 4000.0}, r"turn_deg=4000.0 is out of range: valid is \[-3600.0, 3600.0\]"),
        ({"max_yaw_deg": 95.0}, r"max_yaw_deg=95.0 is out of range"),
        ({"min_width_m": 0.4}, r"min_width_m=0.4 is wider than max_width_m=0.3"),
        ({"file": 3}, r"file=3 must be a path"),
    ],
)
def test_bad_footsteps_parameters_name_the_key(values, match):
    with pytest.raises(ConfigError, match=match):
        FootstepsParams(**values)
    with pytest.raises(ConfigError, match=match):
        Config().replace(footsteps=values)


def test_a_file_means_walk_file():
    assert FootstepsParams(file="steps.csv").walk == "file"
    assert Config().replace(footsteps={"file": "x.toml"}).footsteps.walk == "file"


def test_scaled_limits_follow_each_robot():
    for name in ("g1", "talos"):
        config = robots.config(name)
        robot, limits = config.robot, config.footsteps.limits
        s = robot.leg_length_m / RobotParams().leg_length_m
        assert limits == scaled_limits(robot)
        assert limits.max_length_m == pytest.approx(0.2 * s, abs=1e-4)
        assert limits.min_width_m == pytest.approx(robot.foot_width_m + limits.min_gap_m, abs=1e-4)
        assert limits.max_width_m == pytest.approx(robot.hip_width_m + 0.14 * s, abs=1e-4)
        assert limits.max_yaw_deg == 30.0
        # The robot's own default gait lies inside them.
        assert limits.min_width_m <= config.gait.step_width_m <= limits.max_width_m
        assert config.gait.stride_m <= limits.max_length_m
    assert robots.config("mari3") == Config()


def test_the_sample_count_of_a_footstep_walk_is_its_plans():
    # gait.steps does not count for another walk: a 1000-step gait at a fine dt is
    # refused for the straight walk only, and the plan's own count is checked instead.
    fine = {"gait": {"steps": 1000}, "planner": {"dt_s": 1e-5}}
    with pytest.raises(ConfigError, match=r"samples \(steps=1000"):
        Config().replace(**fine)
    config = Config().replace(**fine, footsteps={"walk": "arc"})
    with pytest.raises(ConfigError, match=r"walk='arc' .*: the walk would have \d+ samples "
                       r"\(15 steps at dt_s=1e-05\)"):  # fmt: skip
        footstep_plan(config)


def test_footsteps_in_a_toml_file(tmp_path):
    (tmp_path / "lists").mkdir()
    (tmp_path / "lists" / "steps.csv").write_text(GOOD_LIST)
    path = tmp_path / "walk.toml"
    path.write_text('[footsteps]\nfile = "lists/steps.csv"\nmax_yaw_deg = 20.0\n')
    config = load_config(path)
    assert config.footsteps.walk == "file"
    assert Path(config.footsteps.file) == tmp_path / "lists" / "steps.csv"  # beside the file
    assert footstep_plan(config).steps == 2
    absolute = tmp_path / "abs.toml"
    absolute.write_text(f'[footsteps]\nfile = "{tmp_path / "lists" / "steps.csv"}"\n')
    assert load_config(absolute).footsteps.file == str(tmp_path / "lists" / "steps.csv")
    # The resolved configuration round-trips (a pattern's meta, a sweep's walk id).
    assert config_from_dict(config.to_dict()) == config


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("[footsteps]\nradius = 0.6\n", r"unknown parameter \[footsteps\] radius: valid are"),
        ("[footsteps]\nradius_m = 'far'\n", r"\[footsteps\] radius_m='far' has the wrong type"),
        ("[footsteps]\nwalk = 'zigzag'\n", r"walk='zigzag' is not valid"),
        ("[footsteps]\nfile = 5\n", r"\[footsteps\] file=5 has the wrong type: expected a string"),
        ("[footsteps]\nwalk = 'arc'\nturn_deg = nan\n", r"turn_deg=nan must be a finite number"),
    ],
)
def test_bad_footsteps_in_a_toml_file(tmp_path, text, match):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=match):
        load_config(path)


def test_the_cli_takes_a_footstep_list(tmp_path):
    good = tmp_path / "good.csv"
    good.write_text(GOOD_LIST)
    parser = build_parser()
    for command in ("plan", "compare"):
        args = parser.parse_args([command, "--footsteps", str(good), "--out", str(tmp_path / "o")])
        config = _config(args)
        assert (config.footsteps.walk, config.footsteps.file) == ("file", str(good))
    assert parser.parse_args(["demo", "--footsteps", str(good)]).footsteps == good
    with pytest.raises(SystemExit):  # simulate plays a saved pattern: it plans nothing
        parser.parse_args(["simulate", "--pattern", "p.npz", "--out", "o", "--footsteps", "x"])


@pytest.mark.parametrize("command", [["plan"], ["compare"], ["demo", "--no-progress"]])
def test_a_bad_footstep_list_is_one_line_before_any_work(tmp_path, capsys, command):
    bad = tmp_path / "bad.csv"
    bad.write_text(BAD_LIST)
    out = tmp_path / "o"
    assert main([*command, "--footsteps", str(bad), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1
    assert "footstep 4 (left) follows a left landing" in err and "bad.csv" in err
    assert not out.exists() or not any(out.iterdir())
