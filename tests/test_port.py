"""A biped ported from its URDF alone, through the porting page's steps (docs/porting.md).

The URDF is generated here: a 12-joint biped with a waist joint listed before the legs,
a jointless root link, feet whose sole meshes are PLY files (a format MuJoCo cannot
read) behind a ``package://`` path and mirrored off the ankle, a link whose inertia
breaks the triangle inequality and a massless link.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from ezr.errors import ConfigError
from ezr.robots import ROBOTS, Sole, UrdfPort

LEGS = {
    side: tuple(f"{side}_{j}" for j in ("hip_yaw", "hip_roll", "hip_pitch", "knee",
                                          "ankle_pitch", "ankle_roll"))
    for side in ("left", "right")
}  # fmt: skip
#: The sole boxes: half length and width, the center's offset from the ankle [m].
SOLE_HALF = (0.09, 0.045)
SOLE_X, SOLE_Y_OUT, SOLE_Z = 0.02, 0.01, -0.06
EFFORT = {"hip": 60.0, "knee": 80.0, "ankle": 40.0}


def _link(name: str, mass: float, inertia: tuple[float, float, float], body: str = "") -> str:
    ixx, iyy, izz = inertia
    return (f'<link name="{name}"><inertial><mass value="{mass}"/><origin xyz="0 0 0"/>'
            f'<inertia ixx="{ixx}" iyy="{iyy}" izz="{izz}" ixy="0" ixz="0" iyz="0"/>'
            f"</inertial>{body}</link>")  # fmt: skip


def _joint(name: str, parent: str, child: str, xyz: str, axis: str, lo: float, hi: float,
           effort: float) -> str:  # fmt: skip
    return (f'<joint name="{name}" type="revolute"><parent link="{parent}"/>'
            f'<child link="{child}"/><origin xyz="{xyz}"/><axis xyz="{axis}"/>'
            f'<limit lower="{lo}" upper="{hi}" effort="{effort}" velocity="20"/>'
            "</joint>")  # fmt: skip


def write_biped(folder: Path) -> Path:
    """A small biped's URDF (and its PLY sole meshes) in ``folder``; its path."""
    import trimesh

    meshes = folder / "meshes"
    meshes.mkdir(parents=True)
    parts = [_joint("waist_yaw", "pelvis", "torso", "0 0 0.1", "0 0 1", -1, 1, 30),
             _link("pelvis", 6.0, (0.05, 0.04, 0.05), '<collision><geometry><box size="0.15 '
                   '0.25 0.1"/></geometry></collision>'),
             # the torso's inertia breaks the triangle inequality (0.1 + 0.1 < 0.5)
             _link("torso", 8.0, (0.1, 0.1, 0.5))]  # fmt: skip
    for side, sign in (("left", 1), ("right", -1)):
        y = sign * SOLE_Y_OUT
        box = trimesh.creation.box(extents=(2 * SOLE_HALF[0], 2 * SOLE_HALF[1], 0.04))
        box.apply_translation((SOLE_X, y, SOLE_Z + 0.02))
        box.export(str(meshes / f"{side}_foot.ply"))
        mesh = f'<mesh filename="package://biped/meshes/{side}_foot.ply"/>'
        foot = (f"<visual><geometry>{mesh}</geometry></visual>"
                f"<collision><geometry>{mesh}</geometry></collision>")  # fmt: skip
        chain = [("hip_yaw", "pelvis", f"0 {sign * 0.08} -0.05", "0 0 1", -0.5, 0.5, "hip"),
                 ("hip_roll", "hip_yaw", "0 0 0", "1 0 0", -0.5, 0.5, "hip"),
                 ("hip_pitch", "hip_roll", "0 0 0", "0 1 0", -1.8, 0.6, "hip"),
                 ("knee", "hip_pitch", "0 0 -0.25", "0 1 0", 0.0, 2.3, "knee"),
                 ("ankle_pitch", "knee", "0 0 -0.25", "0 1 0", -0.9, 0.9, "ankle"),
                 ("ankle_roll", "ankle_pitch", "0 0 0", "1 0 0", -0.5, 0.5, "ankle")]  # fmt: skip
        masses = {"hip_yaw": 0.4, "hip_roll": 0.0, "hip_pitch": 2.0, "knee": 1.5,
                  "ankle_pitch": 0.3, "ankle_roll": 0.8}  # fmt: skip
        for name, parent, xyz, axis, lo, hi, kind in chain:
            parent_link = parent if parent == "pelvis" else f"{side}_{parent}"
            parts.append(_joint(f"{side}_{name}", parent_link, f"{side}_{name}", xyz, axis,
                                lo, hi, EFFORT[kind]))  # fmt: skip
            inertia = (0.0, 0.0, 0.0) if masses[name] == 0.0 else (0.01, 0.01, 0.005)
            parts.append(_link(f"{side}_{name}", masses[name], inertia,
                               foot if name == "ankle_roll" else ""))  # fmt: skip
    path = folder / "biped.urdf"
    path.write_text('<robot name="biped">' + "".join(parts) + "</robot>", encoding="utf-8")
    return path


@pytest.fixture(scope="module")
def biped(tmp_path_factory: pytest.TempPathFactory):
    """The generated biped, ported and registered as ``biped`` (removed afterwards)."""
    import os

    from ezr.robots.model import register

    folder = tmp_path_factory.mktemp("biped")
    cache = os.environ.get("XDG_CACHE_HOME")
    os.environ["XDG_CACHE_HOME"] = str(folder / "cache")
    port = UrdfPort(urdf=str(write_biped(folder)), legs=LEGS, torso="torso",
                    packages={"biped": str(folder)})  # fmt: skip
    try:
        yield register("biped", port), folder
    finally:
        ROBOTS.pop("biped", None)
        if cache is None:
            os.environ.pop("XDG_CACHE_HOME", None)
        else:
            os.environ["XDG_CACHE_HOME"] = cache


def _model():
    from ezr.robots.model import load_model

    return load_model(robot="biped")


def test_the_ports_joints_are_the_models_in_its_order_waist_first(biped):
    robot, _ = biped
    model = _model()
    hinges = tuple(model.joint(i).name for i in range(model.njnt) if model.jnt_type[i] == 3)
    assert robot.joint_names == hinges
    assert hinges[0] == "waist_yaw" and len(hinges) == 13
    assert model.joint(0).name == "root" and model.body(model.jnt_bodyid[0]).name == "pelvis"


def test_each_sole_is_measured_from_its_foot_mesh_mirrored(biped):
    _, folder = biped
    model = _model()
    for side, sign in (("left", 1), ("right", -1)):
        np.testing.assert_allclose(model.site(f"{side}_sole").pos,
                                   (SOLE_X, sign * SOLE_Y_OUT, SOLE_Z), atol=1e-6)  # fmt: skip
        np.testing.assert_allclose(model.geom(f"{side}_foot_collision").size[:2], SOLE_HALF,
                                   atol=1e-6)  # fmt: skip
    converted = list((folder / "cache" / "ezr" / "meshes").glob("*.stl"))
    assert len(converted) == 2  # the PLY meshes, converted once


def test_the_stand_is_flat_on_the_floor_at_the_chosen_height(biped):
    import mujoco

    from ezr.robots.port import HIP_RATIOS

    model = _model()
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("stand").id)
    mujoco.mj_forward(model, data)
    for side in ("left", "right"):
        assert abs(data.site(f"{side}_sole").xpos[2]) < 1e-9
        np.testing.assert_allclose(data.site(f"{side}_sole").xmat, np.eye(3).ravel(), atol=1e-9)
    np.testing.assert_allclose(data.subtree_com[0][:2], 0.0, atol=1e-9)
    knee = data.qpos[model.jnt_qposadr[model.joint("left_knee").id]]
    assert 0.05 < knee < 1.5
    assert min(HIP_RATIOS) <= data.qpos[2] / 0.6 <= 1.0


def test_one_effort_figure_limits_the_joint_and_its_servo(biped):
    model = _model()
    for name, kind in (("left_knee", "knee"), ("right_ankle_pitch", "ankle")):
        joint, actuator = model.joint(name).id, model.actuator(name).id
        assert model.jnt_actfrcrange[joint][1] == EFFORT[kind]
        assert model.actuator_forcerange[actuator][1] == EFFORT[kind]


def test_invalid_inertias_are_balanced_and_massless_links_bounded(biped):
    from ezr.robots.urdf_reader import MIN_MASS_KG

    model = _model()
    np.testing.assert_allclose(model.body_inertia[model.body("torso").id], 0.7 / 3)
    assert model.body_mass[model.body("left_hip_roll").id] == MIN_MASS_KG


def test_the_ported_biped_plans_and_passes_its_feasibility_report(biped):
    from ezr.pipeline import plan_pattern
    from ezr.sim.feasibility import feasibility

    robot, _ = biped
    config = robot.config().replace(gait={"steps": 4}, planner={"iamr_mode": "multibody"})
    report = feasibility(plan_pattern(config))
    assert report.findings and not report.problems, report.summary()


@pytest.mark.slow
def test_the_ported_biped_walks_with_the_stabilizer(biped):
    from ezr import walk

    robot, _ = biped
    config = robot.config().replace(
        gait={"steps": 4}, planner={"iamr_mode": "multibody"}, stabilizer={"type": "dcm"}
    )
    metrics = walk.run(config).metrics
    assert not metrics["fell"]  # a made-up biped: walking, not walking cleanly (the page)
    assert metrics["torque_saturated_joint"] in ROBOTS["biped"].joint_names


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"legs": {**LEGS, "left": LEGS["left"][:5]}}, "legs['left'] must name six joints"),
        ({"legs": {**LEGS, "left": (*LEGS["left"][:5], "left_toe")}}, "left_toe"),
        ({"torso": "chest"}, "torso='chest'"),
        ({"packages": {}}, "package 'biped' is not known"),
        ({"efforts": {"left_elbow": 10.0}}, "left_elbow"),
        ({"soles": None, "urdf": "missing.urdf"}, "urdf='missing.urdf'"),
    ],
)
def test_a_port_that_misses_a_convention_says_which(biped, change, message):
    import dataclasses

    from ezr.robots.port import build_port

    robot, _ = biped
    assert robot.port is not None
    with pytest.raises(ConfigError, match=message.replace("[", r"\[").replace("]", r"\]")):
        build_port(dataclasses.replace(robot.port, **change))


def test_a_taken_name_and_a_sole_override(biped):
    import dataclasses

    from ezr.robots.model import register
    from ezr.robots.port import build_port

    robot, _ = biped
    assert robot.port is not None
    with pytest.raises(ConfigError, match="robot name='biped' is taken"):
        register("biped", robot.port)
    sole = Sole(center=(0.0, 0.0, SOLE_Z), half=(0.08, 0.04))
    model = build_port(dataclasses.replace(robot.port, soles={"left": sole, "right": sole}))
    np.testing.assert_allclose(model.geom("left_foot_collision").size[:2], (0.08, 0.04))
