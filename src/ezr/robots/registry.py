"""The robot layer: one :class:`Robot` per biped, and the registry of packaged robots.

A robot is its MuJoCo model (a folder under ``ezr/robots/models/`` in MuJoCo Menagerie's layout:
``<robot>.xml``, ``scene.xml``, ``README.md``), the joints the planner and the IK drive,
the sole sites and foot rectangles, the standing keyframe, and the planner's figures at
standing (mass, CoM height, CoM inertia, …). Those figures are computed by MuJoCo once
(:func:`ezr.robots.model.standing_robot_params`) and stored beside the model as
``figures.json``, so that planning imports neither MuJoCo nor matplotlib; a test checks
the stored figures against the model.

Select a robot with ``[robot] name = "mari3"`` in a TOML file (other ``[robot]`` keys
still override its figures), ``--robot NAME`` on the command line, or
``ezr.robots.config("mari3")``; ``ezr robots`` lists them. This module is the one step
by which a robot's figures reach a :class:`~ezr.params.Config` (the parameters know no
robot); it holds data only and imports no MuJoCo.
"""

from __future__ import annotations

import dataclasses
import functools
import json
from collections.abc import Mapping
from dataclasses import dataclass, field
from importlib import resources
from typing import Any

from ezr.errors import ConfigError
from ezr.params import (
    Config,
    FootstepsParams,
    RobotParams,
    StabilizerParams,
    scaled_gait,
    scaled_limits,
)
from ezr.robots.port_spec import UrdfPort

__all__ = ["ROBOTS", "Robot", "config", "demo_stabilizer", "get_robot", "open_loop_note",
           "robot_names"]  # fmt: skip

#: The two sides, in the order the porting code visits them.
SIDES = ("left", "right")


@dataclass(frozen=True)
class Robot:
    """A packaged biped.

    Attributes:
        name: registry key, as in ``[robot] name``.
        title: one line for listings.
        model_dir: the model folder inside the package (``robots/models/<name>``).
        robot_file: the bare robot's MJCF file in ``model_dir`` (none for a built one).
        scene_file: the robot with floor and light.
        joints: the actuated hinges in the pattern's ``q`` order, where the registry
            states it (MARI-3: the paper's q1..q12 and the waist); else read from the
            model (its ``figures.json``): see :attr:`joint_names`.
        leg_joints: per side (``"right"``, ``"left"``), the six leg joints from the hip
            down: hip yaw, roll, pitch, knee, ankle pitch, roll.
        sole_sites: per side, the site at the sole's center, z up, x forward (the
            porting conventions' ``right_sole`` and ``left_sole`` by default).
        stand_key: the standing keyframe's name.
        ik: the inverse kinematics it uses: ``"heuristic17"`` (the paper's (17)-(19),
            :class:`ezr.robots.ik.CoMIK`) or ``"legs6"`` (any two 6-DOF legs,
            :class:`ezr.robots.leg_ik.LegIK`).
        source: where the model and its figures come from.
        builder: ``"module:function"`` that assembles the model (``function(scene)``
            returns an ``MjModel``) when it is not an MJCF file in ``model_dir``.
        port: the URDF port that builds the model (:class:`UrdfPort`), when neither an
            MJCF file nor a builder does.
        stored: the planner's figures held in memory (a robot registered at run time,
            :func:`ezr.robots.model.register`), instead of ``model_dir/figures.json``.
        extra: the pip extra its model needs (``pip install 'ezr[extra]'``), if any.
        stabilizer: ``[stabilizer]`` gains of its own, where the defaults (MARI-3's) do
            not suit it, as ``(name, value)`` pairs; each measured (docs: robots, and
            the stabilizer).
        gait: ``[gait]`` values of its own over the scaled default gait
            (:func:`ezr.params.scaled_gait`), as ``(name, value)`` pairs; each measured.
        open_loop: why no plan stands it without feedback, for a robot whose servos
            cannot (empty for one that walks open loop): ``ezr demo`` then runs its
            modes with the DCM stabilizer, and an open-loop run says why it falls.
    """

    name: str
    title: str
    model_dir: str
    leg_joints: dict[str, tuple[str, ...]]
    source: str
    robot_file: str = ""
    scene_file: str = ""
    joints: tuple[str, ...] = ()
    sole_sites: dict[str, str] = field(
        default_factory=lambda: {"right": "right_sole", "left": "left_sole"}
    )
    stand_key: str = "stand"
    ik: str = "legs6"
    builder: str | None = None
    port: UrdfPort | None = None
    stored: Mapping[str, Any] | None = None
    extra: str | None = None
    stabilizer: tuple[tuple[str, Any], ...] = ()
    gait: tuple[tuple[str, Any], ...] = ()
    open_loop: str = ""

    @property
    def joint_names(self) -> tuple[str, ...]:
        """The actuated hinges in the pattern's ``q`` order.

        :attr:`joints` where the registry states them, else the model's hinges in its
        order, as its figures store them.
        """
        if self.joints:
            return self.joints
        if self.stored is not None:
            return _joints_of(self.name, self.stored)
        return _stored_joints(self.name)

    def figures(self) -> dict[str, Any]:
        """The planner's figures at standing, as stored in ``figures.json``.

        Raises:
            ConfigError: the stored file is missing or unreadable.
        """
        if self.stored is not None:
            return dict(self.stored)
        path = resources.files("ezr").joinpath(self.model_dir, "figures.json")
        try:
            data = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, ValueError) as exc:
            raise ConfigError(f"robot {self.name!r}: cannot read its figures: {exc}") from None
        if not isinstance(data, dict):
            raise ConfigError(f"robot {self.name!r}: figures.json must hold an object")
        return data

    def params(self) -> RobotParams:
        """The planner's figures at standing (:meth:`figures`) as :class:`RobotParams`."""
        if self.stored is not None:
            return _params_of(self.name, self.stored)
        return _stored_params(self.name)

    def config(self) -> Config:
        """The built-in defaults for this robot: a :class:`~ezr.params.Config`.

        Its figures, the default gait and step limits scaled to it
        (:func:`ezr.params.scaled_gait`, :func:`ezr.params.scaled_limits`) with its own
        gait values and stabilizer gains, if any (:attr:`gait`, :attr:`stabilizer`);
        ``mari3`` gets the built-in defaults unchanged.
        """
        robot = self.params()
        stabilizer = dataclasses.replace(StabilizerParams(), **dict(self.stabilizer))
        gait = dataclasses.replace(scaled_gait(robot), **dict(self.gait))
        footsteps = FootstepsParams().with_limits(scaled_limits(robot))
        return Config(robot=robot, gait=gait, stabilizer=stabilizer, footsteps=footsteps)


@functools.cache
def _stored_joints(name: str) -> tuple[str, ...]:
    return _joints_of(name, ROBOTS[name].figures())


def _joints_of(name: str, figures: Mapping[str, Any]) -> tuple[str, ...]:
    names = figures.get("joint_names")
    if not isinstance(names, list) or not names:
        raise ConfigError(f"robot {name!r}: its figures list no joint_names")
    return tuple(str(n) for n in names)


@functools.cache
def _stored_params(name: str) -> RobotParams:
    return _params_of(name, ROBOTS[name].figures())


def _params_of(name: str, figures: Mapping[str, Any]) -> RobotParams:
    fields = {f.name for f in dataclasses.fields(RobotParams)} - {"name"}
    values = {k: figures[k] for k in fields if k in figures}
    if "inertia_kgm2" in values:
        values["inertia_kgm2"] = tuple(
            tuple(float(v) for v in row) for row in values["inertia_kgm2"]
        )
    return RobotParams(**values, name=name)


_MARI3_LEGS = {
    side: tuple(
        f"{side}_{j}"
        for j in ("hip_yaw", "hip_roll", "hip_pitch", "knee", "ankle_pitch", "ankle_roll")
    )
    for side in ("right", "left")
}

_G1_LEGS = {
    side: tuple(
        f"{side}_{j}_joint"
        for j in ("hip_yaw", "hip_roll", "hip_pitch", "knee", "ankle_pitch", "ankle_roll")
    )
    for side in ("right", "left")
}
_TALOS_LEGS = {
    side: tuple(f"leg_{side}_{i}_joint" for i in range(1, 7)) for side in ("right", "left")
}
#: The packaged robots by name.
ROBOTS: dict[str, Robot] = {
    "mari3": Robot(
        name="mari3",
        title="MARI-3-class biped, 13 joints, 40 kg, 1.2 m (ezr's model)",
        model_dir="robots/models/mari3",
        robot_file="mari3.xml",
        scene_file="scene.xml",
        joints=(*_MARI3_LEGS["right"], *_MARI3_LEGS["left"], "waist_yaw"),
        leg_joints=_MARI3_LEGS,
        ik="heuristic17",
        source="src/ezr/robots/models/mari3/README.md",
    ),
    # The G1 at its vendor's drive figures, with stabilizer gains derived from its soft
    # servos (its README, "What holds it", measures each): feed-forward torques (without,
    # the servos sag and it falls at 1.2 s); foot damping D = kp × 0.05 s = 2 N·m·s/rad
    # up to 0.4 rad (the CoP at the toe under its weight); a 4 mm ZMP margin on its 6 cm
    # sole; no CoM offset (through soft hips it makes the torso's pitch swing grow, a fall
    # at 7.2 s with 1 cm); pelvis inclination control, the double support's load split by
    # torque and swing-foot levelling (the soft legs tilt the pelvis and land 1-2 cm off);
    # the plan following each landing (half-way, no hardware draw walks) and giving back
    # 35 % of its shift a step (all ten hardware draws walk, against 9); the IMU's attitude
    # through its gyro (unfiltered, 2 of 10 draws walk); the CoM offset calibrated in the
    # first double support (8 of 10 draws walk without); the swing hip's pitch turned back
    # by the pelvis's pitch (a pushed pelvis put the swing foot 5 cm short; without it
    # draw 3's ZMP is inside 96.7 %, with it 99.7 %, and the backward pushes survived go
    # from 10-20 N to 50-60 N and more). The 20-step walk meets every ideal-profile target
    # (the CoM 1.2 mm RMS from the plan as planned).
    "g1": Robot(
        name="g1",
        title="Unitree G1, 29 joints, 33 kg, 1.3 m, its vendor's PD gains (example-robot-data)",
        model_dir="robots/models/g1",
        leg_joints=_G1_LEGS,
        source="src/ezr/robots/models/g1/README.md",
        builder="ezr.robots.urdf:build_g1",
        extra="robots",
        stabilizer=(
            ("step_max_m", 0.12),
            ("max_height_offset_m", 0.01),
            ("ankle_damping_nms_per_rad", 2.0),
            ("max_ankle_offset_rad", 0.4),
            ("zmp_margin_m", 0.004),
            ("pelvis_gain_per_s", 5.0),
            ("swing_pitch_share", 1.0),
            ("load_split_gain", 1.0),
            ("load_feedback_gain", 0.5),
            ("landing_follow", 1.0),
            ("landing_return", 0.35),
            ("max_com_offset_m", 0.0),
            ("attitude_filter_s", 0.5),
            ("com_calibration_s", 0.7),
        ),
        open_loop=(
            "at its vendor's PD gains it cannot stand without feedback: its ankle pitch "
            "servos' 40 N·m/rad are a fifth of the gravity stiffness about the ankles (the "
            "model's README); g1_stiff plays its plans open loop"
        ),
    ),
    "talos": Robot(
        name="talos",
        title="PAL Robotics Talos, 32 joints, 90 kg, 1.75 m (example-robot-data URDF)",
        model_dir="robots/models/talos",
        leg_joints=_TALOS_LEGS,
        source="src/ezr/robots/models/talos/README.md",
        builder="ezr.robots.urdf:build_talos",
        extra="robots",
        # Foot damping for 90 kg (with feed-forward torques): 75 N·m·s/rad tilts 1.3°,
        # 150 0.9°, 300-1200 0.7° (examples/robots.toml, study foot_damping).
        stabilizer=(("ankle_damping_nms_per_rad", 1200.0),),
        # The swing foot's rise over 0.16 s of its 0.47 s single support, not the 0.12 s
        # that Froude scaling gives: the 20-step `dcm` walk (ideal) rides an edge 0.0 %
        # of the time instead of 3.5 %, its CoM 8.3 mm RMS from the plan instead of 11.5;
        # on the hardware profile, seeds 0-4, edge 0-1.5 % against 0-1.1 %, no fall
        # either way (benchmarks/g1_targets.py --rows others).
        gait=(("swing_rise_s", 0.16),),
    ),
}

_ROMEO_LEGS = {
    side: tuple(
        f"{side[0].upper()}{j}"
        for j in ("HipYaw", "HipRoll", "HipPitch", "KneePitch", "AnklePitch", "AnkleRoll")
    )
    for side in ("right", "left")
}
# Aldebaran's Romeo, ported from its URDF alone (docs: porting): joints, limits, masses
# and soles read or measured from it, the standing height chosen from its joint ranges.
ROBOTS["romeo"] = Robot(
    name="romeo",
    title="Aldebaran Romeo, 55 joints, 41 kg, 1.4 m (example-robot-data URDF, ported)",
    model_dir="robots/models/romeo",
    leg_joints=_ROMEO_LEGS,
    source="src/ezr/robots/models/romeo/README.md",
    port=UrdfPort(
        urdf="example-robot-data:robots/romeo_description/urdf/romeo.urdf",
        legs=_ROMEO_LEGS,
        torso="torso",
    ),
    extra="robots",
    # A gait its ankles can do, found by the feasibility report (docs: porting): the
    # scaled default's 4.6 cm foot height drives the swing ankle's pitch to -38° against
    # its -30° limit (2 cm: within), the 0.11 s swing rise its hip yaw past its 9.2 N·m
    # (0.16 s: within) and the 4 cm ZMP offset its ankle pitch past 25.8 N·m (3 cm).
    gait=(("foot_height_m", 0.02), ("swing_rise_s", 0.16), ("zmp_x_m", 0.03)),
)

# The G1's kinematics and masses on stiff position servos (300 N·m/rad per N·m of effort
# limit, one box per sole): not the real robot's drives. Its purpose: the G1 played open
# loop, as the paper plays its robot (the IAMR modes compared without feedback); at the
# real gains no plan stands open loop (`g1`'s README).
ROBOTS["g1_stiff"] = dataclasses.replace(
    ROBOTS["g1"],
    name="g1_stiff",
    title="Unitree G1 on stiff position servos, one box per sole (open-loop playback)",
    model_dir="robots/models/g1_stiff",
    source="src/ezr/robots/models/g1_stiff/README.md",
    builder="ezr.robots.urdf:build_g1_stiff",
    open_loop="",
    # No levelling of the swing foot (with it the stiff G1 fell under `dcm` at 6.4 s) and
    # MARI-3's earlier footstep and foot-height limits (12 cm, 1 cm: with 18 cm and 2 cm
    # it fell at 3.8 s, its foot rolling over an edge). With its soles' 5 ms contact the
    # feed-forward torques help (20 steps, ideal: walks, edge 19 %, against a fall at
    # 8.9 s without; benchmarks/g1_targets.py --robot g1_stiff --rows ideal feedforward).
    stabilizer=(
        ("swing_level_gain_per_s", 0.0),
        ("step_max_m", 0.12),
        ("max_height_offset_m", 0.01),
    ),
)


def open_loop_note(name: str, stabilizer: str) -> str:
    """Why a run of packaged robot ``name`` with ``stabilizer`` falls by design, or ``""``.

    Only a robot that cannot stand without feedback (:attr:`Robot.open_loop`), run with
    stabilizer ``none``, gets a note.
    """
    robot = ROBOTS.get(name)
    if robot is None or not robot.open_loop or stabilizer != "none":
        return ""
    return f"{name} falls open loop by design: {robot.open_loop}"


def demo_stabilizer(name: str, stabilizer: str | None) -> tuple[str, str]:
    """The demo's stabilizer for robot ``name``, and the note that says why.

    When not given: ``none`` (the paper's open-loop playback), or ``dcm`` for a robot
    that cannot stand open loop (:attr:`Robot.open_loop`). The note: why the modes run
    with the stabilizer, or why they fall (:func:`open_loop_note`); ``""`` for neither.
    """
    note = open_loop_note(name, stabilizer or "none")
    if stabilizer is not None:
        return stabilizer, note
    return ("dcm", f"{note}; its modes run with the DCM stabilizer") if note else ("none", "")


def robot_names() -> tuple[str, ...]:
    """Names of the packaged robots, sorted."""
    return tuple(sorted(ROBOTS))


def get_robot(name: str) -> Robot:
    """The packaged robot called ``name``.

    Raises:
        ConfigError: no robot of that name; the message lists the valid ones.
    """
    if not isinstance(name, str) or name not in ROBOTS:
        raise ConfigError(
            f"robot name={name!r} is not a packaged robot: valid are {', '.join(robot_names())}"
        )
    return ROBOTS[name]


def config(name: str) -> Config:
    """The built-in defaults for the packaged robot ``name`` (:meth:`Robot.config`).

    Raises:
        ConfigError: no robot of that name; the message lists the valid ones.
    """
    return get_robot(name).config()
