"""The robot layer: registry, stored planner figures, robot selection, light planning."""

import dataclasses
import subprocess
import sys

import numpy as np
import pytest

from ezr import robots
from ezr.cli import main
from ezr.config_file import config_from_dict
from ezr.errors import ConfigError
from ezr.params import Config, RobotParams
from ezr.robots import ROBOTS, get_robot, robot_names
from ezr.robots.model import load_model, standing_robot_params

FIGURES_TOL = 1e-9


@pytest.mark.parametrize("name", sorted(ROBOTS))
def test_stored_figures_equal_what_mujoco_computes(name):
    stored = get_robot(name).params()
    computed = standing_robot_params(load_model(robot=name), name)
    for field in dataclasses.fields(stored):
        a, b = getattr(stored, field.name), getattr(computed, field.name)
        if field.name == "name":
            continue
        np.testing.assert_allclose(a, b, rtol=0, atol=FIGURES_TOL, err_msg=field.name)
    assert stored.name == name


def test_default_robot_figures_are_mari3s_stored_ones():
    # The parameters know no robot: their defaults are MARI-3's figures, copied exactly.
    assert RobotParams() == get_robot("mari3").params()


@pytest.mark.parametrize("name", sorted(ROBOTS))
def test_registry_matches_the_model(name):
    robot = get_robot(name)
    model = load_model(robot=name)
    joints = tuple(model.joint(i).name for i in range(model.njnt) if model.jnt_type[i] != 0)
    assert joints == robot.joint_names
    for side in ("left", "right"):
        assert len(robot.leg_joints[side]) == 6
        assert set(robot.leg_joints[side]) <= set(robot.joint_names)
        model.site(robot.sole_sites[side])  # exists
    assert model.key(robot.stand_key).id >= 0


def test_planning_imports_neither_mujoco_nor_matplotlib():
    code = (
        "import sys\n"
        "from ezr import Config, plan\n"
        "p = plan(Config().replace(gait={'steps': 2}))\n"
        "assert len(p) > 100\n"
        "bad = [m for m in ('mujoco', 'matplotlib') if m in sys.modules]\n"
        "assert not bad, bad\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          check=False)  # fmt: skip
    assert proc.returncode == 0, proc.stderr


def test_robot_name_in_toml_takes_its_figures_and_keys_still_override():
    config = config_from_dict({"robot": {"name": "mari3", "com_height_m": 0.54}})
    assert config.robot.name == "mari3"
    assert config.robot.com_height_m == 0.54
    assert config.robot.mass_kg == get_robot("mari3").params().mass_kg
    assert robots.config("mari3") == Config()


def test_unknown_robot_is_refused_with_the_valid_names(capsys):
    valid = ", ".join(robot_names())
    with pytest.raises(
        ConfigError, match=rf"name='atlas' is not a packaged robot: valid are {valid}"
    ):
        config_from_dict({"robot": {"name": "atlas"}})
    with pytest.raises(ConfigError, match=r"name=3 has the wrong type"):
        config_from_dict({"robot": {"name": 3}})
    with pytest.raises(SystemExit):
        main(["plan", "--robot", "atlas", "--out", "x"])
    assert "invalid choice: 'atlas'" in capsys.readouterr().err


def test_ezr_robots_lists_every_robot_with_its_figures(capsys):
    assert main(["robots"]) == 0
    text = capsys.readouterr().out
    for name in robot_names():
        figures = get_robot(name).params()
        assert f"{name}: " in text
        assert f"CoM height {figures.com_height_m:.4f} m" in text


@pytest.mark.parametrize("name", sorted(ROBOTS))
def test_model_compiles_and_stands_for_two_seconds(name):
    import mujoco

    model = load_model(robot=name)
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key(get_robot(name).stand_key).id)
    mujoco.mj_forward(model, data)
    com0 = data.subtree_com[0].copy()
    for _ in range(round(2.0 / model.opt.timestep)):
        mujoco.mj_step(model, data)
    pelvis = data.xmat[model.body("pelvis").id].reshape(3, 3)
    assert np.degrees(np.arccos(pelvis[2, 2])) < 1.0
    assert np.linalg.norm(data.subtree_com[0] - com0) < 0.01
    assert all(w.number == 0 for w in data.warning)


@pytest.mark.parametrize("name", sorted(ROBOTS))
def test_fk_of_ik_on_a_planned_walk(name):
    import mujoco

    from ezr.pipeline import plan_pattern

    config = robots.config(name).replace(gait={"steps": 2, "start_s": 0.3, "stop_s": 0.3})
    pattern = plan_pattern(config)
    model = load_model(robot=name)
    data = mujoco.MjData(model)
    robot = get_robot(name)
    adr = [model.jnt_qposadr[model.joint(n).id] for n in robot.joint_names]
    for k in range(len(pattern)):  # every sample
        data.qpos[0:3], data.qpos[3:7] = pattern.base_pos[k], pattern.base_quat[k]
        data.qpos[adr] = pattern.q[k]
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        assert np.max(np.abs(data.subtree_com[0] - pattern.com_pos[k])) < 1e-6, k
        for side, feet in (("left", pattern.foot_left), ("right", pattern.foot_right)):
            sole = data.site(robot.sole_sites[side]).xpos
            assert np.max(np.abs(sole - feet[k])) < 1e-6, (k, side)


#: Robots that walk open loop. Not the G1 at its vendor's PD gains (``g1``): its ankle
#: servos (40 N·m/rad) are a fifth of the gravity stiffness about the ankles (m g l ≈ 200
#: N·m/rad), so no plan stands it without feedback; its kinematics and masses on stiff
#: servos (``g1_stiff``) do.
WALKING = ("g1_stiff", "mari3", "romeo", "talos")


@pytest.mark.slow
@pytest.mark.parametrize("name", WALKING)
def test_four_multibody_steps_in_closed_loop_without_a_fall(name):
    from ezr import plan
    from ezr.sim.simulate import simulate

    config = robots.config(name).replace(gait={"steps": 4}, planner={"iamr_mode": "multibody"})
    result = simulate(plan(config))
    assert not result.fell
    assert result.metrics()["distance_m"] > 2.5 * config.gait.stride_m  # 3 strides planned


def test_a_missing_robots_extra_says_how_to_install_it(monkeypatch):
    from importlib import metadata

    import ezr.robots.model as model_module
    import ezr.robots.urdf_reader as urdf

    def missing(name):
        raise metadata.PackageNotFoundError(name)

    monkeypatch.setattr(urdf.metadata, "distribution", missing)
    model_module._built.cache_clear()
    try:
        with pytest.raises(ConfigError, match=r"pip install 'ezr\[robots\]'"):
            load_model(robot="g1")
    finally:
        model_module._built.cache_clear()
    # The figures are stored: planning needs no model.
    assert get_robot("g1").params().mass_kg > 30.0


def test_robots_own_stabilizer_gains_reach_their_configs() -> None:
    from ezr.config_file import config_from_dict
    from ezr.params import Config
    from ezr.robots import ROBOTS

    for name, robot in ROBOTS.items():
        config = config_from_dict({"robot": {"name": name}})
        assert config == robots.config(name)
        for key, value in robot.stabilizer:
            assert getattr(config.stabilizer, key) == value
    assert robots.config("talos").stabilizer.ankle_damping_nms_per_rad == 1200.0
    assert robots.config("talos").stabilizer.feedforward
    assert robots.config("g1_stiff").stabilizer.feedforward
    assert robots.config("g1_stiff").stabilizer.swing_level_gain_per_s == 0.0
    assert robots.config("g1").stabilizer.feedforward
    assert robots.config("mari3").stabilizer.feedforward
    assert robots.config("mari3").stabilizer == Config().stabilizer


def test_a_robot_that_cannot_stand_open_loop_says_why_and_its_demo_stabilizes(capsys) -> None:  # type: ignore[no-untyped-def]
    from ezr.cli.commands import _warn_open_loop
    from ezr.robots.registry import demo_stabilizer, open_loop_note

    stabilizer, note = demo_stabilizer("g1", None)
    assert stabilizer == "dcm" and "40 N·m/rad" in note and "g1_stiff" in note
    assert note.endswith("its modes run with the DCM stabilizer")
    assert demo_stabilizer("g1", "none") == ("none", open_loop_note("g1", "none"))
    assert open_loop_note("g1", "none").startswith("g1 falls open loop by design")
    assert demo_stabilizer("g1", "dcm") == ("dcm", "")
    for name in ("mari3", "talos", "g1_stiff", "romeo"):  # they stand on their servos
        assert demo_stabilizer(name, None) == ("none", "")
    _warn_open_loop(robots.config("g1"))
    assert "ezr: g1 falls open loop by design" in capsys.readouterr().err
    _warn_open_loop(robots.config("g1").replace(stabilizer={"type": "dcm"}))
    _warn_open_loop(robots.config("mari3"))
    assert capsys.readouterr().err == ""


def test_simulating_a_g1_pattern_open_loop_says_why_it_falls(tmp_path, capsys) -> None:  # type: ignore[no-untyped-def]
    import argparse

    from ezr.cli.commands import _warn_open_loop_pattern
    from ezr.pipeline import plan_pattern

    config = robots.config("g1").replace(gait={"steps": 2}, planner={"iamr_mode": "zero"})
    path = plan_pattern(config).save(tmp_path / "pattern.npz")
    args = argparse.Namespace(pattern=path, config=None, stabilizer=None, profile=None, seed=None)
    _warn_open_loop_pattern(args)
    assert "ezr: g1 falls open loop by design" in capsys.readouterr().err
    _warn_open_loop_pattern(argparse.Namespace(**{**vars(args), "stabilizer": "dcm"}))
    _warn_open_loop_pattern(argparse.Namespace(**{**vars(args), "pattern": tmp_path / "none"}))
    assert capsys.readouterr().err == ""


#: (robot, profile, edge share at most): the stabilized 4-step walk of each robot on each
#: profile, so that a change to shared control code is seen on all of them (the G1's 20
#: steps are tested below). The stiff G1 rides an edge (17 % ideal, 15 % hardware).
CLOSED_LOOP = [
    ("mari3", "ideal", 0.01),
    ("mari3", "hardware", 0.01),
    ("talos", "ideal", 0.01),
    ("talos", "hardware", 0.01),
    ("g1_stiff", "ideal", 0.25),
    ("g1_stiff", "hardware", 0.25),
    ("g1", "ideal", 0.01),
    ("g1", "hardware", 0.03),
    ("romeo", "ideal", 0.01),
    ("romeo", "hardware", 0.01),
]


@pytest.mark.slow
@pytest.mark.parametrize(("name", "profile", "edge"), CLOSED_LOOP)
def test_four_stabilized_steps_per_robot_and_profile(name: str, profile: str, edge: float) -> None:
    from ezr import walk

    config = robots.config(name).replace(
        gait={"steps": 4},
        planner={"iamr_mode": "multibody"},
        stabilizer={"type": "dcm"},
        simulation={"profile": profile},
    )
    metrics = walk.run(config).metrics
    assert not metrics["fell"]
    assert metrics["zmp_on_edge_ratio"] <= edge
    if edge <= 0.01:
        assert metrics["zmp_inside_support_ratio"] >= 0.99


@pytest.mark.slow
def test_the_stiff_g1_plays_its_multibody_plan_open_loop() -> None:
    # Its purpose: the G1's plan played without feedback. No flight and the foot flat: at
    # MuJoCo's default 20 ms contact time constant it bounced on its soles (airborne
    # 57 ms, tilt 3.8° in these four steps), at its model's 5 ms it does not.
    from ezr import walk

    config = robots.config("g1_stiff").replace(
        gait={"steps": 4}, planner={"iamr_mode": "multibody"}
    )
    metrics = walk.run(config).metrics
    assert not metrics["fell"] and metrics["airborne_s"] <= 0.01
    assert metrics["foot_tilt_max_deg"] <= 2.0 and metrics["zmp_inside_support_ratio"] >= 0.97


@pytest.mark.slow
def test_the_g1_walks_twenty_steps_on_the_ideal_profile() -> None:
    """Issue 25's ideal-profile targets, on the G1 at its vendor's drives."""
    from ezr import walk

    config = robots.config("g1").replace(
        gait={"steps": 20}, planner={"iamr_mode": "multibody"}, stabilizer={"type": "dcm"}
    )
    m = walk.run(config).metrics
    assert not m["fell"]
    assert m["zmp_inside_support_ratio"] >= 0.995 and m["zmp_on_edge_ratio"] <= 0.01
    assert m["foot_tilt_max_deg"] <= 1.0 and m["airborne_s"] == 0.0
    assert m["normal_force_peak_ratio"] <= 2.0 and m["swing_contact_ratio"] <= 0.01
    # The plan follows each landed foot where it takes the support and steers back to its
    # planned path: the CoM tracks the plan it follows (1.7 mm RMS) and stays 2.4 mm RMS
    # from the plan as planned.
    assert m["com_adjusted_rms_error_m"] <= 0.003
    assert m["com_rms_error_m"] <= 0.01


@pytest.mark.slow
def test_the_g1_walks_twenty_steps_on_a_hardware_draw() -> None:
    """Issue 25's hardware-profile targets on one of the draws it walks (all of seeds 0-9 do)."""
    from ezr import walk

    config = robots.config("g1").replace(
        gait={"steps": 20},
        planner={"iamr_mode": "multibody"},
        stabilizer={"type": "dcm"},
        simulation={"profile": "hardware", "seed": 0},
    )
    m = walk.run(config).metrics
    assert not m["fell"]
    assert m["zmp_inside_support_ratio"] >= 0.98 and m["zmp_on_edge_ratio"] <= 0.03
