"""The MARI-3-class MuJoCo model: loading it and its standing-posture figures.

The model files live in the package (``ezr/robots/models/mari3``) and are found through
:mod:`importlib.resources`, never through the working directory.
"""

from __future__ import annotations

import copy
import dataclasses
import functools
import json
from collections.abc import Iterable, Iterator, Mapping
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ezr.errors import ConfigError, EzrError, SimulationError
from ezr.params import RobotParams
from ezr.robots import get_robot
from ezr.robots.port_spec import UrdfPort
from ezr.robots.registry import ROBOTS, SIDES, Robot

if TYPE_CHECKING:
    import mujoco

__all__ = [
    "HIP_HEIGHT_STAND_M",
    "JOINT_NAMES",
    "centroidal_inertia",
    "figures_path",
    "joint_ranges",
    "load_model",
    "register",
    "standing_robot_params",
    "stored_figures",
    "write_figures",
]

#: The 13 hinge joints in model order: the paper's q1..q6 (right leg), q7..q12 (left
#: leg), then the waist.
JOINT_NAMES: tuple[str, ...] = (
    "right_hip_yaw",
    "right_hip_roll",
    "right_hip_pitch",
    "right_knee",
    "right_ankle_pitch",
    "right_ankle_roll",
    "left_hip_yaw",
    "left_hip_roll",
    "left_hip_pitch",
    "left_knee",
    "left_ankle_pitch",
    "left_ankle_roll",
    "waist_yaw",
)

#: Pelvis (hip joint) height above the floor in the ``stand`` keyframe [m].
HIP_HEIGHT_STAND_M = 0.525


def joint_ranges(
    model: mujoco.MjModel, names: Iterable[str]
) -> Iterator[tuple[int, str, float, float]]:
    """The limited joints among ``names``: (column, name, low, high) [rad], in order."""
    for i, name in enumerate(names):
        joint = model.joint(str(name))
        if model.jnt_limited[joint.id]:
            low, high = (float(v) for v in model.jnt_range[joint.id])
            yield i, str(name), low, high


def load_model(scene: bool = True, robot: str = "mari3") -> mujoco.MjModel:
    """Load a packaged robot's MuJoCo model (:mod:`ezr.robots`).

    Args:
        scene: load its ``scene.xml`` (robot, floor and light) when true, else the bare
            robot (``mari3.xml``).
        robot: the robot's registry name.

    Returns:
        The compiled model, with the sensors of :mod:`ezr.robots.sensors`: a copy of
        the one compiled (or assembled) once per process, so that a caller may change it.

    Raises:
        ConfigError: no packaged robot of that name.
        SimulationError: the model file is missing or does not compile.
    """
    entry = get_robot(robot)
    if entry.builder is not None or entry.port is not None:
        return copy.copy(_built(robot, scene))
    return copy.copy(_compiled(robot, scene))


@functools.cache
def _compiled(robot: str, scene: bool) -> mujoco.MjModel:
    """A robot's MJCF model compiled once per process (callers get copies)."""
    import mujoco

    from ezr.robots.sensors import add_sensors, foot_bodies

    entry = get_robot(robot)
    name = entry.scene_file if scene else entry.robot_file
    root = resources.files("ezr").joinpath(entry.model_dir)
    try:
        with resources.as_file(root) as folder:
            spec = mujoco.MjSpec.from_file(str(folder / name))
            add_sensors(spec, foot_bodies(spec))
            return spec.compile()
    except (ValueError, FileNotFoundError) as exc:
        raise SimulationError(f"cannot load model {entry.model_dir}/{name}: {exc}") from exc


@functools.cache
def _built(robot: str, scene: bool) -> mujoco.MjModel:
    """A robot assembled by its builder, once per process (callers get copies)."""
    import importlib

    entry = get_robot(robot)
    try:
        if entry.port is not None:
            from ezr.robots.port import build_port

            model: mujoco.MjModel = build_port(entry.port, scene)
        else:
            assert entry.builder is not None
            module, function = entry.builder.split(":")
            model = getattr(importlib.import_module(module), function)(scene)
    except EzrError:
        raise
    except (ValueError, FileNotFoundError) as exc:
        raise SimulationError(f"cannot assemble the model of robot {robot!r}: {exc}") from exc
    return model


def _stand_data(model: mujoco.MjModel) -> mujoco.MjData:
    import mujoco

    key = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, "stand")
    if key < 0:
        raise SimulationError("the model has no 'stand' keyframe")
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, key)
    mujoco.mj_forward(model, data)
    return data


def centroidal_inertia(model: mujoco.MjModel, data: mujoco.MjData) -> NDArray[np.float64]:
    """Whole-body inertia tensor about the whole-body CoM, world axes.

    ``sum_i R_i I_i R_i^T + m_i ((d_i . d_i) E - d_i d_i^T)`` with ``d_i`` the offset of
    body i's CoM from the whole-body CoM. Needs ``mj_kinematics`` (and ``mj_comPos``) run
    on ``data``.

    Args:
        model: the model.
        data: its data after forward kinematics.

    Returns:
        (3, 3) inertia tensor [kg·m²].
    """
    com = np.asarray(data.subtree_com[0])
    inertia = np.zeros((3, 3))
    for b in range(1, model.nbody):
        rot = np.asarray(data.ximat[b]).reshape(3, 3)
        d = np.asarray(data.xipos[b]) - com
        m = float(model.body_mass[b])
        inertia += rot @ np.diag(model.body_inertia[b]) @ rot.T
        inertia += m * (float(d @ d) * np.eye(3) - np.outer(d, d))
    return inertia


def standing_robot_params(
    model: mujoco.MjModel | None = None,
    robot: str = "mari3",
    legs: Mapping[str, tuple[str, ...]] | None = None,
) -> RobotParams:
    """The planner's robot figures, computed by MuJoCo at the ``stand`` keyframe.

    Args:
        model: the robot's model (``load_model(robot=robot)`` when omitted), with the
            porting conventions' names (sole sites, foot collision boxes).
        robot: its registry name (for its hip pitch joints).
        legs: its leg joints (:attr:`Robot.leg_joints`), for a robot not yet registered.

    Returns:
        Total mass, CoM height above the sole plane, centroidal inertia (world axes),
        foot length and width (the collision box), hip width, straight-leg length (hip
        point to sole) and CoM height above the hip points.
    """
    import mujoco

    if model is None:
        model = load_model(robot=robot)
    legs = get_robot(robot).leg_joints if legs is None else legs
    hip = {side: legs[side][2] for side in ("right", "left")}
    data = _stand_data(model)
    com = np.asarray(data.subtree_com[0]).copy()
    right = np.asarray(data.site("right_sole").xpos)
    left = np.asarray(data.site("left_sole").xpos)
    sole_z = 0.5 * (right[2] + left[2])
    hip_r = np.asarray(data.xanchor[model.joint(hip["right"]).id])
    hip_l = np.asarray(data.xanchor[model.joint(hip["left"]).id])
    foot_half = model.geom_size[model.geom("right_foot_collision").id]
    # Straight leg: hip point to sole along the chain with all joints at zero.
    zero = mujoco.MjData(model)
    mujoco.mj_kinematics(model, zero)
    leg = float(
        np.linalg.norm(zero.xanchor[model.joint(hip["right"]).id] - zero.site("right_sole").xpos)
    )
    inertia = centroidal_inertia(model, data)
    rows = tuple((float(r[0]), float(r[1]), float(r[2])) for r in inertia)
    return RobotParams(
        name=robot,
        mass_kg=float(mujoco.mj_getTotalmass(model)),
        com_height_m=float(com[2] - sole_z),
        inertia_kgm2=rows,
        foot_length_m=float(2.0 * foot_half[0]),
        foot_width_m=float(2.0 * foot_half[1]),
        hip_width_m=float(np.linalg.norm(hip_l - hip_r)),
        leg_length_m=leg,
        com_above_hip_m=float(com[2] - 0.5 * (hip_r[2] + hip_l[2])),
    )


def stored_figures(
    model: mujoco.MjModel, robot: str, legs: Mapping[str, tuple[str, ...]]
) -> dict[str, Any]:
    """A robot's planner figures and its hinges in model order, as ``figures.json`` has them.

    The figures are :func:`standing_robot_params`'s; ``joint_names`` the hinges.
    """
    import mujoco

    params = standing_robot_params(model, robot, legs=legs)
    data: dict[str, Any] = {k: v for k, v in dataclasses.asdict(params).items() if k != "name"}
    data["inertia_kgm2"] = [list(row) for row in params.inertia_kgm2]
    hinges = np.flatnonzero(model.jnt_type == mujoco.mjtJoint.mjJNT_HINGE)
    data["joint_names"] = [model.joint(int(i)).name for i in hinges]
    return data


def register(
    name: str,
    port: UrdfPort,
    *,
    title: str | None = None,
    stabilizer: Mapping[str, Any] | None = None,
    gait: Mapping[str, Any] | None = None,
) -> Robot:
    """Make ``port`` a robot of the registry under ``name``, for this process.

    Builds its model and computes its planner figures (:func:`stored_figures`); from
    then on ``ezr.robots.config(name)``, ``Config.for_robot(name)``, ``[robot] name`` and the
    walk take it as a packaged robot. ``stabilizer`` and ``gait`` are its own
    ``[stabilizer]`` and ``[gait]`` values (:attr:`Robot.stabilizer`, :attr:`Robot.gait`).

    Raises:
        ConfigError: the name is taken or the port is invalid.
    """
    if not isinstance(name, str) or not name.isidentifier():
        raise ConfigError(f"robot name={name!r} must be an identifier (letters, digits, _)")
    if name in ROBOTS:
        raise ConfigError(f"robot name={name!r} is taken (ezr robots lists them)")
    from ezr.robots.port import build_port

    legs = {side: tuple(port.legs.get(side, ())) for side in SIDES}
    model = build_port(port, scene=True)
    robot = Robot(
        name=name, title=title or f"{name} (ported from {Path(port.urdf).name})",
        model_dir="", leg_joints=legs, source=port.urdf, port=port,
        stored=stored_figures(model, name, legs),
        stabilizer=tuple((stabilizer or {}).items()), gait=tuple((gait or {}).items()),
    )  # fmt: skip
    try:
        robot.config()
    except TypeError as exc:  # a [stabilizer] or [gait] key that does not exist
        raise ConfigError(f"robot {name!r}: {exc}") from None
    ROBOTS[name] = robot
    return robot


def figures_path(robot: str = "mari3") -> Path:
    """Where a packaged robot's stored planner figures are (``figures.json``)."""
    entry = get_robot(robot)
    return Path(str(resources.files("ezr").joinpath(entry.model_dir, "figures.json")))


def write_figures(robot: str = "mari3") -> Path:
    """Compute a robot's planner figures with MuJoCo and store them as ``figures.json``.

    Run ``python -m ezr.robots.model`` after changing a model; a test fails while the stored
    figures differ from the model's.
    """
    from ezr.io import write_atomic

    data = stored_figures(load_model(robot=robot), robot, get_robot(robot).leg_joints)
    text = json.dumps(data, indent=2) + "\n"
    path = figures_path(robot)
    return write_atomic(path, lambda tmp: tmp.write_text(text, encoding="utf-8"))


if __name__ == "__main__":
    from ezr.robots import robot_names

    for _name in robot_names():
        print(f"wrote {write_figures(_name)}")
