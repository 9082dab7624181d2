"""Any biped from its URDF: a :class:`~ezr.robots.port_spec.UrdfPort` built for the walk.

:func:`build_port` reads from the URDF what it states and measures what it implies: the
joints and their order, ranges and effort limits, the base (its root link, given a
floating joint), the feet (the bodies the ankle-roll joints move), each sole's
rectangle (:func:`measure_soles`, from the foot's collision geometry, left and right
apart) and the standing height (:func:`choose_hip_ratio`, from the joint ranges and the
default gait's reach); :mod:`ezr.robots.assembly` adds the porting conventions' parts.
:func:`ezr.robots.model.register` makes a port a robot of the registry for this process,
by name, as a packaged one (the docs' porting page walks through it).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ezr.errors import ConfigError
from ezr.params import GaitParams, RobotParams
from ezr.robots.assembly import Feet, assemble, stand_posture
from ezr.robots.drives import per_nm_drive
from ezr.robots.port_spec import Sole, UrdfPort
from ezr.robots.registry import SIDES
from ezr.robots.urdf_reader import example_robot_data, urdf_spec

if TYPE_CHECKING:
    import mujoco

__all__ = ["build_port", "choose_hip_ratio", "measure_soles", "urdf_file"]

#: How far above a foot's lowest point its geometry still counts as sole [m]: a sole's
#: rounded rim (Romeo's rises 5 mm over its outer 1-2 cm).
SOLE_DEPTH_M = 0.005
#: The standing heights :func:`choose_hip_ratio` tries, as shares of the straight leg.
HIP_RATIOS = tuple(round(0.97 - 0.01 * i, 2) for i in range(13))
_ERD = "example-robot-data:"


def urdf_file(port: UrdfPort) -> Path:
    """The port's URDF file (``example-robot-data:`` resolved in that package).

    Raises:
        ConfigError: the file does not exist.
    """
    if port.urdf.startswith(_ERD):
        path = example_robot_data() / port.urdf.removeprefix(_ERD)
    else:
        path = Path(port.urdf).expanduser()
    if not path.is_file():
        raise ConfigError(f"urdf={port.urdf!r}: no such file")
    return path


def _packages(port: UrdfPort) -> dict[str, Path]:
    packages = {name: Path(folder) for name, folder in port.packages.items()}
    if "example-robot-data" not in packages:
        try:
            packages["example-robot-data"] = example_robot_data()
        except ConfigError:
            pass  # a mesh that names it says so (urdf_reader._resolve)
    return packages


def _check_legs(model: mujoco.MjModel, port: UrdfPort) -> None:
    import mujoco

    hinge = mujoco.mjtJoint.mjJNT_HINGE
    hinges = {model.joint(i).name for i in range(model.njnt) if model.jnt_type[i] == hinge}
    for side in SIDES:
        legs = tuple(port.legs.get(side, ()))
        if len(legs) != 6:
            raise ConfigError(
                f"legs[{side!r}] must name six joints (hip yaw, roll, pitch, knee, ankle "
                f"pitch, roll), got {len(legs)}: {legs}"
            )
        missing = [name for name in legs if name not in hinges]
        if missing:
            raise ConfigError(f"legs[{side!r}]: {missing} are not revolute joints of the URDF")
    try:
        model.body(port.torso)
    except KeyError:
        raise ConfigError(f"torso={port.torso!r} is not a link of the URDF (or is fused into "
                          "its parent by a fixed joint: name that parent)") from None  # fmt: skip


def _foot_body(model: mujoco.MjModel, legs: tuple[str, ...]) -> str:
    """The body the ankle-roll joint (the leg's last) moves."""
    return str(model.body(model.jnt_bodyid[model.joint(legs[5]).id]).name)


def _body_points(model: mujoco.MjModel, body: int) -> np.ndarray:
    """(n, 3) points of a body's collision geometry in the body's frame [m].

    A mesh's vertices; any other geom's bounding-box corners.
    """
    import mujoco

    points = []
    corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
    for g in np.flatnonzero(model.geom_bodyid == body):
        if not (model.geom_contype[g] or model.geom_conaffinity[g]):
            continue  # a visual geom
        rot = np.zeros(9)
        mujoco.mju_quat2Mat(rot, model.geom_quat[g])
        if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH:
            mesh = model.geom_dataid[g]
            start = model.mesh_vertadr[mesh]
            local = model.mesh_vert[start : start + model.mesh_vertnum[mesh]]
        else:
            center, half = model.geom_aabb[g, :3], model.geom_aabb[g, 3:]
            local = center + corners * half
        points.append(local @ rot.reshape(3, 3).T + model.geom_pos[g])
    return np.concatenate(points) if points else np.zeros((0, 3))


def measure_soles(
    model: mujoco.MjModel, feet: Mapping[str, str], depth: float = SOLE_DEPTH_M
) -> dict[str, Sole]:
    """Each foot's sole rectangle, measured from its collision geometry.

    The sole is the foot's geometry within ``depth`` of its lowest point (the foot
    body's z is taken as the sole's normal): its center is the middle of that
    geometry's x-y extent at the lowest point's height, its half sizes that extent's.

    Raises:
        ConfigError: a foot has no collision geometry (give ``UrdfPort(soles=...)``).
    """
    soles = {}
    for side in SIDES:
        points = _body_points(model, model.body(feet[side]).id)
        if len(points) == 0:
            raise ConfigError(
                f"the {side} foot {feet[side]!r} has no collision geometry to measure its "
                "sole from: give UrdfPort(soles={...})"
            )
        low = float(points[:, 2].min())
        sole = points[points[:, 2] <= low + depth]
        lo, hi = sole[:, :2].min(axis=0), sole[:, :2].max(axis=0)
        center = (float(0.5 * (lo[0] + hi[0])), float(0.5 * (lo[1] + hi[1])), low)
        soles[side] = Sole(center=center, half=(float(0.5 * (hi[0] - lo[0])),
                                                float(0.5 * (hi[1] - lo[1]))))  # fmt: skip
    return soles


def _leg_margin(model: mujoco.MjModel, legs: Mapping[str, tuple[str, ...]], q: np.ndarray) -> float:
    """The leg joints' least room [rad]: to their ranges, and each knee's from straight."""
    room = np.inf
    for side in SIDES:
        for i, name in enumerate(legs[side]):
            joint = model.joint(name).id
            angle = float(q[model.jnt_qposadr[joint]])
            if model.jnt_limited[joint]:
                low, high = model.jnt_range[joint]
                room = min(room, angle - low, high - angle)
            if i == 3:  # a straight knee is the leg's singularity
                room = min(room, abs(angle))
    return float(room)


def choose_hip_ratio(model: mujoco.MjModel, legs: Mapping[str, tuple[str, ...]]) -> float:
    """The standing height (hips over the straight leg) that leaves the legs most room.

    Of :data:`HIP_RATIOS`, the one whose stance and whose double-support stance at the
    default gait's stride (:func:`ezr.params.scaled_gait`'s, MARI-3's scaled by leg
    length, the feet that far apart at that height) keep every leg joint furthest from
    its range and each knee furthest from straight. ``model`` has its sole sites.

    Raises:
        ConfigError: no height lets the legs stand and take the stride.
    """
    import mujoco

    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    hip = data.xanchor[model.joint(legs["right"][2]).id]
    leg = float(np.linalg.norm(hip - data.site("right_sole").xpos))
    stride = GaitParams().stride_m * leg / RobotParams().leg_length_m
    best, best_room = None, -np.inf
    for ratio in HIP_RATIOS:
        rooms = []
        for apart in (0.0, stride):
            q, residual = stand_posture(model, legs, ratio, apart)
            rooms.append(_leg_margin(model, legs, q) if residual < 1e-6 else -np.inf)
        if min(rooms) > best_room:
            best, best_room = ratio, min(rooms)
    if best is None or best_room <= 0.0:
        raise ConfigError(
            "no standing height lets the legs stand and take the default stride within "
            "their joint ranges: give UrdfPort(hip_ratio=...) and a shorter [gait] stride_m"
        )
    return best


def build_port(port: UrdfPort, scene: bool = True) -> mujoco.MjModel:
    """The port's robot assembled for the walk, with its ``stand`` keyframe.

    Raises:
        ConfigError: the URDF or the port names what does not exist, or a foot has no
            sole to measure; the message names the parameter.
    """
    spec, base = urdf_spec(urdf_file(port), _packages(port))
    try:
        bare = spec.compile()
    except ValueError as exc:  # MuJoCo's compiler names the element
        raise ConfigError(f"urdf={port.urdf!r}: MuJoCo cannot compile it: {exc}") from None
    _check_legs(bare, port)
    bodies = {side: _foot_body(bare, tuple(port.legs[side])) for side in SIDES}
    soles = dict(port.soles) if port.soles is not None else measure_soles(bare, bodies)
    feet = Feet(
        body=bodies,
        center={side: soles[side].center for side in SIDES},
        half={side: soles[side].half for side in SIDES},
    )
    legs = {side: tuple(port.legs[side]) for side in SIDES}

    def ratio(model: mujoco.MjModel) -> float:
        return choose_hip_ratio(model, legs) if port.hip_ratio is None else port.hip_ratio

    drive = per_nm_drive(port.armature, port.kv_per_kp, port.kp_per_nm)
    return assemble(
        spec, scene=scene, base=base, feet=feet, torso=port.torso, legs=legs, drive=drive,
        efforts=port.efforts, hip_ratio=ratio,
    )  # fmt: skip
