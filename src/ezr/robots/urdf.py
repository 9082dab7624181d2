"""Real humanoids from URDF (the ``example-robot-data`` package), assembled for MuJoCo.

Each adapter gives what the URDF does not say (its leg joints, sole outline, drives) and
leaves the rest to :mod:`ezr.robots.assembly` (the porting conventions' parts);
:mod:`ezr.robots.port` builds any other biped from a declarative
:class:`~ezr.robots.port_spec.UrdfPort` instead.

The G1 and Talos adapters are registered as ``g1`` (``g1_stiff``) and ``talos``
(:mod:`ezr.robots`);
each model's README gives its choices.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ezr.robots.assembly import Feet, assemble
from ezr.robots.drives import G1_CONTACT_POINTS, g1_drive, per_nm_drive
from ezr.robots.registry import get_robot
from ezr.robots.urdf_reader import example_robot_data, urdf_spec

if TYPE_CHECKING:
    import mujoco

__all__ = [
    "build_g1",
    "build_g1_stiff",
    "build_talos",
    "example_robot_data",
    "velocity_limits",
]

#: The G1 sole: the rectangle spanning its URDF's four contact spheres' floor points,
#: center (its bottom) in the ankle-roll link and half sizes [m].
_G1_SOLE_CENTER = (0.035, 0.0, -0.035)
_G1_SOLE_HALF = (0.085, 0.03)
#: The stiff G1's sole box, its only contact (the rectangle of its spheres, rounded up).
_G1_STIFF_SOLE_HALF = (0.09, 0.03)
#: The stiff G1's sole contact (MuJoCo ``solref``: time constant [s], damping ratio),
#: taken over the floor's (geom priority 1): at MuJoCo's default 0.02 s the robot bounces
#: on its soles (a vertical mode of about 0.13 s, which the 0.11 s swing rise excites).
_G1_STIFF_SOLREF = (0.005, 1.0)
#: The Talos sole (its URDF's sole frame): center in the ankle-roll link, half sizes [m].
_TALOS_SOLE_CENTER = (-0.0057, 0.0, -0.1074)
_TALOS_SOLE_HALF = (0.11, 0.067)


#: Each URDF robot's file in example-robot-data, by registry name.
URDF_FILES = {
    "g1": "robots/g1_description/urdf/g1_29dof_rev_1_0.urdf",
    "g1_stiff": "robots/g1_description/urdf/g1_29dof_rev_1_0.urdf",
    "talos": "robots/talos_data/robots/talos_reduced.urdf",
}


def velocity_limits(robot: str) -> dict[str, float]:
    """The URDF's joint velocity limits of a URDF robot by joint name [rad/s] (else none).

    MuJoCo keeps no velocity limit on a joint; the feasibility report reads them here.
    """
    import xml.etree.ElementTree as ET

    from ezr.robots import get_robot

    entry = get_robot(robot)
    if entry.port is not None:
        from ezr.robots.port import urdf_file

        path = urdf_file(entry.port)
    elif robot in URDF_FILES:
        path = example_robot_data() / URDF_FILES[robot]
    else:
        return {}
    root = ET.fromstring(path.read_text(encoding="utf-8"))
    out = {}
    for joint in root.findall("joint"):
        limit = joint.find("limit")
        if limit is not None and float(limit.get("velocity", 0.0)) > 0.0:
            out[str(joint.get("name"))] = float(limit.get("velocity", 0.0))
    return out


def _spec(robot: str) -> tuple[mujoco.MjSpec, str]:
    """A packaged URDF robot's spec and its base body (:func:`ezr.robots.urdf_reader.urdf_spec`)."""
    root = example_robot_data()
    return urdf_spec(root / URDF_FILES[robot], {"example-robot-data": root})


def build_g1(scene: bool = True) -> mujoco.MjModel:
    """The Unitree G1 at its vendor's drive figures and its URDF's four contact spheres.

    Unitree's real-robot PD gains, Menagerie's armature and dry friction, the URDF's
    effort limits (:func:`ezr.robots.drives.g1_drive`), the four contact spheres per
    foot with the sole box as their outline, and a ``stand`` key whose servo targets
    carry the standing torques; the model's README cites every figure.
    :func:`build_g1_stiff` is the same robot on stiff position servos.

    Args:
        scene: with the floor and the light.

    Returns:
        The compiled model, with its ``stand`` keyframe.
    """
    feet = Feet.mirrored(
        body={side: f"{side}_ankle_roll_link" for side in ("left", "right")},
        center=_G1_SOLE_CENTER,
        half=_G1_SOLE_HALF,
        points=G1_CONTACT_POINTS,
    )
    spec, base = _spec("g1")
    return assemble(
        spec, scene=scene, base=base, feet=feet, torso="torso_link",
        legs=get_robot("g1").leg_joints, drive=g1_drive, hold=True,
    )  # fmt: skip


def build_g1_stiff(scene: bool = True) -> mujoco.MjModel:
    """The G1's kinematics and masses on stiff position servos, one box per sole.

    Servos at 300 N·m/rad per N·m of effort limit (armature 0.03 kg·m²), as stiff as
    MARI-3's and Talos's: the G1 played open loop, as the paper plays its robot. Not the
    real robot's drives (:func:`build_g1` is). The sole boxes' contact is stiffer than
    MuJoCo's default (time constant 5 ms, :data:`_G1_STIFF_SOLREF`; the model's README).

    Args:
        scene: with the floor and the light (else the bare robot, still free-floating).

    Returns:
        The compiled model, with its ``stand`` keyframe.
    """
    feet = Feet.mirrored(
        body={side: f"{side}_ankle_roll_link" for side in ("left", "right")},
        center=_G1_SOLE_CENTER,
        half=_G1_STIFF_SOLE_HALF,
    )
    spec, base = _spec("g1_stiff")
    model = assemble(
        spec, scene=scene, base=base, feet=feet, torso="torso_link",
        legs=get_robot("g1").leg_joints, drive=per_nm_drive(armature=0.03, kv_per_kp=0.02),
    )  # fmt: skip
    for side in ("left", "right"):
        sole = model.geom(f"{side}_foot_collision").id
        model.geom_solref[sole] = _G1_STIFF_SOLREF
        model.geom_priority[sole] = 1
    return model


def build_talos(scene: bool = True) -> mujoco.MjModel:
    """PAL Robotics' Talos (``talos_reduced.urdf``, 32 joints), assembled for the walk.

    Args:
        scene: with the floor and the light.

    Returns:
        The compiled model, with its ``stand`` keyframe.
    """
    spec, base = _spec("talos")
    feet = Feet.mirrored(
        body={side: f"leg_{side}_6_link" for side in ("left", "right")},
        center=_TALOS_SOLE_CENTER,
        half=_TALOS_SOLE_HALF,
    )
    # Talos's harmonic-drive joints: a larger reflected inertia (0.1 kg m²), less damping.
    return assemble(
        spec, scene=scene, base=base, feet=feet, torso="torso_2_link",
        legs=get_robot("talos").leg_joints, drive=per_nm_drive(armature=0.1, kv_per_kp=0.01),
    )  # fmt: skip
