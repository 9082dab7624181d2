"""Real humanoids from URDF (the ``example-robot-data`` package), assembled for MuJoCo.

MuJoCo's URDF import gives a fixed-base tree of collision geoms. :func:`build_g1` adds
what the walk needs, with :class:`mujoco.MjSpec`, under the names every packaged robot
uses (the porting conventions of the docs' robots page): a free joint ``root`` on the
``pelvis`` body, a floor and a light, ``left_sole``/``right_sole`` sites at the sole
centers (z up, x forward), ``left_foot_collision``/``right_foot_collision`` boxes as the
soles' outlines (the feet's only contact geoms, or, where the robot's contact spheres
are given, as the G1's, the outline the support polygon is taken from while the spheres
touch the floor), a ``torso`` site, position servos on every hinge (per-joint gains,
rotor inertia and friction from :class:`ezr.robots.drives.Drive`) whose torque limits are the URDF's
effort limits, no contacts between the robot's own bodies,
and a ``stand`` keyframe solved by the generic leg IK (:mod:`ezr.robots.leg_ik`).

The G1 and Talos adapters are registered as ``g1`` and ``talos`` (:mod:`ezr.robots`);
each model's README gives its choices.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ezr.errors import ConfigError
from ezr.robots.drives import G1_CONTACT_POINTS, MEASURED_DRIVES, Drive, g1_drive, per_nm_drive
from ezr.robots.sensors import add_sensors

if TYPE_CHECKING:
    import mujoco

__all__ = [
    "G1_LEGS",
    "TALOS_LEGS",
    "build_g1",
    "build_g1_vendor",
    "build_talos",
    "example_robot_data",
    "velocity_limits",
]

#: The G1's leg joints in the registry's order: hip yaw, roll, pitch, knee, ankle pitch,
#: ankle roll.
G1_LEGS = {
    side: tuple(
        f"{side}_{j}_joint"
        for j in ("hip_yaw", "hip_roll", "hip_pitch", "knee", "ankle_pitch", "ankle_roll")
    )
    for side in ("right", "left")
}
#: The G1 sole: the rectangle spanning its URDF's four contact spheres' floor points,
#: center (its bottom) in the ankle-roll link and half sizes [m].
_G1_SOLE_CENTER = (0.035, 0.0, -0.035)
_G1_SOLE_HALF = (0.085, 0.03)
#: The stiff G1's sole box, its only contact (the rectangle of its spheres, rounded up).
_G1_STIFF_SOLE_HALF = (0.09, 0.03)
#: Talos's leg joints, registry order (its URDF's own: yaw, roll, pitch, knee, ankle).
TALOS_LEGS = {
    side: tuple(f"leg_{side}_{i}_joint" for i in range(1, 7)) for side in ("right", "left")
}
#: The Talos sole (its URDF's sole frame): center in the ankle-roll link, half sizes [m].
_TALOS_SOLE_CENTER = (-0.0057, 0.0, -0.1074)
_TALOS_SOLE_HALF = (0.11, 0.067)


#: Each URDF robot's file in example-robot-data, by registry name.
URDF_FILES = {
    "g1": "robots/g1_description/urdf/g1_29dof_rev_1_0.urdf",
    "g1_vendor": "robots/g1_description/urdf/g1_29dof_rev_1_0.urdf",
    "talos": "robots/talos_data/robots/talos_reduced.urdf",
}


def velocity_limits(robot: str) -> dict[str, float]:
    """The URDF's joint velocity limits of a URDF robot by joint name [rad/s] (else none).

    MuJoCo keeps no velocity limit on a joint; the feasibility report reads them here.
    """
    import xml.etree.ElementTree as ET

    relative = URDF_FILES.get(robot)
    if relative is None:
        return {}
    root = ET.fromstring((example_robot_data() / relative).read_text(encoding="utf-8"))
    out = {}
    for joint in root.iter("joint"):
        limit = joint.find("limit")
        if limit is not None and float(limit.get("velocity", 0.0)) > 0.0:
            out[str(joint.get("name"))] = float(limit.get("velocity", 0.0))
    return out


def example_robot_data() -> Path:
    """The folder of the ``example-robot-data`` package's robots.

    Raises:
        ConfigError: the package is not installed; the message says how to install it.
    """
    try:
        dist = metadata.distribution("example-robot-data")
    except metadata.PackageNotFoundError:
        raise ConfigError(
            "the real robots need the example-robot-data package: pip install 'ezr[robots]' "
            "(make test installs it)"
        ) from None
    root = Path(str(dist.locate_file("cmeel.prefix/share/example-robot-data")))
    if not (root / "robots").is_dir():
        raise ConfigError(f"example-robot-data is installed but {root}/robots is missing")
    return root


def _urdf_spec(relative: str, prepend: str = "") -> mujoco.MjSpec:
    """The URDF as an ``MjSpec``, mesh paths resolved, ``prepend`` put inside <robot>."""
    import re

    import mujoco

    root = example_robot_data()
    text = (root / relative).read_text(encoding="utf-8")
    text = text.replace("package://example-robot-data/", f"{root}/")
    # Keep the visual meshes (drawn in videos and snapshots; they never collide).
    prepend = '<mujoco><compiler discardvisual="false"/></mujoco>' + prepend
    text = re.sub(r"(<robot[^>]*>)", lambda m: m.group(1) + prepend, text, count=1)
    return mujoco.MjSpec.from_string(text)


@dataclass(frozen=True)
class _Feet:
    """Where a URDF robot's soles are.

    Attributes:
        body: per side, the body the sole is on.
        center: the sole center in that body [m].
        half: half length and width of the sole rectangle [m].
        points: contact spheres (x, y, z, radius) in that body [m]; when given they are
            the foot's contacts and the sole box only its outline (no contact).
    """

    body: dict[str, str]
    center: tuple[float, float, float]
    half: tuple[float, float]
    points: tuple[tuple[float, float, float, float], ...] = ()


def _assemble(
    spec: mujoco.MjSpec,
    *,
    scene: bool,
    base: str,
    feet: _Feet,
    torso: str,
    legs: dict[str, tuple[str, ...]],
    drive: Callable[[str, float], Drive],
    hold: bool = False,
) -> mujoco.MjModel:
    """Add the porting conventions' parts to a URDF robot and solve its ``stand`` key.

    ``drive(joint, effort)`` gives each hinge's servo and joint figures from its name and
    its URDF effort limit [N·m]. With ``hold`` the ``stand`` key's servo targets carry
    the standing torques (:func:`_holding_ctrl`), for servos soft enough to sag.
    """
    import mujoco

    spec.option.timestep = 0.001
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    if spec.body(base).name != "pelvis":
        spec.body(base).name = "pelvis"
    for geom in spec.geoms:  # the robot touches the floor only, never itself
        if geom.contype or geom.conaffinity:  # a collision geom (visual ones have 0, 0)
            geom.contype, geom.conaffinity = 1, 0
    for side in ("left", "right"):
        foot = spec.body(feet.body[side])
        for geom in list(foot.geoms):  # the sole box is the foot's only contact
            if geom.contype or geom.conaffinity:
                spec.delete(geom)
        x, y, z = feet.center
        foot.add_site(name=f"{side}_sole", pos=[x, y, z])
        box = 0 if feet.points else 1  # with contact points the box is the outline only
        foot.add_geom(
            name=f"{side}_foot_collision", type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[*feet.half, 0.005], pos=[x, y, z + 0.005], contype=box, conaffinity=0,
            rgba=[0.3, 0.3, 0.35, 1.0],
        )  # fmt: skip
        for i, (px, py, pz, radius) in enumerate(feet.points):
            foot.add_geom(
                name=f"{side}_foot_point{i}", type=mujoco.mjtGeom.mjGEOM_SPHERE,
                size=[radius, 0, 0], pos=[px, py, pz], contype=1, conaffinity=0,
            )  # fmt: skip
    spec.body(torso).add_site(name="torso")
    for joint in spec.joints:
        if joint.type != mujoco.mjtJoint.mjJNT_HINGE:
            continue
        effort = float(joint.actfrcrange[1]) if joint.actfrcrange[1] > 0 else 50.0
        d = drive(joint.name, effort)
        # The URDF has no rotor inertia; a geared motor's reflected inertia keeps a stiff
        # servo on a light link (a wrist) stable at the 1 ms step.
        joint.armature = d.armature
        if d.damping:
            joint.damping = d.damping
        if d.frictionloss:
            joint.frictionloss = d.frictionloss
        act = spec.add_actuator(name=joint.name, target=joint.name)
        act.trntype = mujoco.mjtTrn.mjTRN_JOINT
        act.set_to_position(kp=d.kp, kv=d.kv)
        act.forcelimited = True
        act.forcerange = [-effort, effort]
    if scene:
        spec.worldbody.add_geom(
            name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0, 0, 0.05],
            contype=0, conaffinity=1, rgba=[0.35, 0.4, 0.45, 1.0],
        )  # fmt: skip
        spec.worldbody.add_light(pos=[0, 0, 3], dir=[0, 0, -1])
    add_sensors(spec, feet.body)
    if hold:  # the drives are the real robot's: the hardware profile keeps them
        spec.add_numeric(name=MEASURED_DRIVES, data=[1.0])
    standing = spec.compile()
    qpos = _stand(standing, legs)
    ctrl = _holding_ctrl(standing, qpos) if hold else qpos[7:]
    spec.add_key(name="stand", qpos=qpos.tolist(), ctrl=ctrl.tolist())
    return spec.compile()


def _holding_ctrl(model: mujoco.MjModel, qpos: NDArray[np.float64]) -> NDArray[np.float64]:
    """(nu,) servo targets that hold ``qpos`` against gravity [rad].

    Each target leads its joint by ``τ / kp``, ``τ`` the joint's static torque when the
    soles carry the weight (their wrenches the least-norm split that balances the
    pelvis's six rows of the gravity forces): a soft servo at its joint angle would sag.
    """
    import mujoco

    data = mujoco.MjData(model)
    data.qpos[:] = qpos
    mujoco.mj_forward(model, data)
    gravity = data.qfrc_bias.copy()  # at rest: the generalized gravity forces
    jac = np.zeros((12, model.nv))
    for i, side in enumerate(("left", "right")):
        site = model.site(f"{side}_sole").id
        mujoco.mj_jacSite(model, data, jac[6 * i : 6 * i + 3], jac[6 * i + 3 : 6 * i + 6], site)
    wrench = np.linalg.lstsq(jac[:, :6].T, gravity[:6], rcond=None)[0]
    torque = gravity - jac.T @ wrench
    dofs = model.jnt_dofadr[model.actuator_trnid[:, 0]]
    joints = model.jnt_qposadr[model.actuator_trnid[:, 0]]
    return qpos[joints] + torque[dofs] / model.actuator_gainprm[:, 0]


def _g1_spec() -> mujoco.MjSpec:
    spec = _urdf_spec(URDF_FILES["g1"])
    spec.body("pelvis").add_freejoint(name="root")
    return spec


def build_g1(scene: bool = True) -> mujoco.MjModel:
    """The Unitree G1 (29 DOF, ``g1_29dof_rev_1_0.urdf``), assembled for the walk.

    Stiff position servos (300 N·m/rad per N·m of effort limit, armature 0.03 kg·m²)
    and one box per sole as its contact: the G1 ezr's stabilizer walks.
    :func:`build_g1_vendor` is the G1 at the real robot's published drive figures.

    Args:
        scene: with the floor and the light (else the bare robot, still free-floating).

    Returns:
        The compiled model, with its ``stand`` keyframe.
    """
    feet = _Feet(
        body={side: f"{side}_ankle_roll_link" for side in ("left", "right")},
        center=_G1_SOLE_CENTER,
        half=_G1_STIFF_SOLE_HALF,
    )
    return _assemble(
        _g1_spec(), scene=scene, base="pelvis", feet=feet, torso="torso_link", legs=G1_LEGS,
        drive=per_nm_drive(armature=0.03, kv_per_kp=0.02),
    )  # fmt: skip


def build_g1_vendor(scene: bool = True) -> mujoco.MjModel:
    """The Unitree G1 at its vendor's drive figures and its URDF's four contact spheres.

    Unitree's real-robot PD gains, Menagerie's armature and dry friction, the URDF's
    effort limits (:func:`ezr.robots.drives.g1_drive`), the four contact spheres per
    foot with the sole box as their outline, and a ``stand`` key whose servo targets
    carry the standing torques; the model's README cites every figure.

    Args:
        scene: with the floor and the light.

    Returns:
        The compiled model, with its ``stand`` keyframe.
    """
    feet = _Feet(
        body={side: f"{side}_ankle_roll_link" for side in ("left", "right")},
        center=_G1_SOLE_CENTER,
        half=_G1_SOLE_HALF,
        points=G1_CONTACT_POINTS,
    )
    return _assemble(
        _g1_spec(), scene=scene, base="pelvis", feet=feet, torso="torso_link", legs=G1_LEGS,
        drive=g1_drive, hold=True,
    )  # fmt: skip


def build_talos(scene: bool = True) -> mujoco.MjModel:
    """PAL Robotics' Talos (``talos_reduced.urdf``, 32 joints), assembled for the walk.

    Args:
        scene: with the floor and the light.

    Returns:
        The compiled model, with its ``stand`` keyframe.
    """
    # The URDF's root link has no joint and would be merged into the world: a floating
    # joint from a new root makes it the free-floating pelvis.
    spec = _urdf_spec(
        "robots/talos_data/robots/talos_reduced.urdf",
        prepend='<link name="ezr_world"/><joint name="root" type="floating">'
        '<parent link="ezr_world"/><child link="base_link"/></joint>',
    )
    feet = _Feet(
        body={side: f"leg_{side}_6_link" for side in ("left", "right")},
        center=_TALOS_SOLE_CENTER,
        half=_TALOS_SOLE_HALF,
    )
    # Talos's harmonic-drive joints: a larger reflected inertia (0.1 kg m²), less damping.
    return _assemble(
        spec, scene=scene, base="base_link", feet=feet, torso="torso_2_link",
        legs=TALOS_LEGS, drive=per_nm_drive(armature=0.1, kv_per_kp=0.01),
    )  # fmt: skip


def _stand(
    model: mujoco.MjModel, legs: dict[str, tuple[str, ...]], hip_ratio: float = 0.9
) -> NDArray[np.float64]:
    """A standing posture: soles flat on the floor, knees bent, CoM over their middle.

    Solved with the generic leg IK from a bent-knee guess, for a CoM height at which the
    hips are ``hip_ratio`` of the straight-leg height above the floor.
    """
    import mujoco

    from ezr.robots.leg_ik import _rotation_error

    data = mujoco.MjData(model)
    guess = np.zeros(model.nq)
    guess[3] = 1.0
    bend = {2: -0.35, 3: 0.7, 4: -0.35}  # hip pitch, knee, ankle pitch
    for side in ("left", "right"):
        for index, angle in bend.items():
            guess[model.jnt_qposadr[model.joint(legs[side][index]).id]] = angle
    mujoco.mj_kinematics(model, data)
    straight = -min(data.site(f"{s}_sole").xpos[2] for s in ("left", "right"))
    data.qpos[:] = guess
    mujoco.mj_kinematics(model, data)
    mujoco.mj_comPos(model, data)
    # Place the soles on the floor under the hips, the CoM over their midpoint.
    feet = np.array([data.site(f"{s}_sole").xpos for s in ("left", "right")])
    guess[0:3] -= [feet[:, 0].mean(), feet[:, 1].mean(), feet[:, 2].mean()]
    height = hip_ratio * straight
    guess[2] = height
    names = [*legs["right"], *legs["left"]]
    adr = np.array([model.jnt_qposadr[model.joint(n).id] for n in names])
    dofs = np.array([0, 1, 2, *[model.jnt_dofadr[model.joint(n).id] for n in names]])
    width = abs(feet[0, 1] - feet[1, 1])
    targets = {"left": np.array([0.0, width / 2, 0.0]), "right": np.array([0.0, -width / 2, 0.0])}
    jp, jr = np.zeros((3, model.nv)), np.zeros((3, model.nv))
    q = guess.copy()
    for _ in range(50):
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        res = [data.subtree_com[0][:2], [data.qpos[2] - height]]
        rows = []
        mujoco.mj_jacSubtreeCom(model, data, jp, 0)
        rows.append(jp[:2, dofs])
        row = np.zeros((1, len(dofs)))
        row[0, 2] = 1.0
        rows.append(row)
        for side in ("right", "left"):
            site = model.site(f"{side}_sole").id
            mujoco.mj_jacSite(model, data, jp, jr, site)
            rot = data.site_xmat[site].reshape(3, 3)
            res += [data.site_xpos[site] - targets[side], _rotation_error(rot)]
            rows += [jp[:, dofs], jr[:, dofs]]
        r = np.concatenate([np.ravel(x) for x in res])
        if np.max(np.abs(r)) < 1e-12:
            break
        dx = np.linalg.lstsq(np.vstack(rows), r, rcond=None)[0]
        q[0:3] -= dx[0:3]
        q[adr] -= dx[3:]
    return q
