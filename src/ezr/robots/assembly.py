"""A URDF biped assembled for the walk: the porting conventions' parts, added with ``MjSpec``.

:func:`assemble` adds to a URDF robot's spec (:func:`ezr.robots.urdf_reader.urdf_spec`)
what the walk needs under the names every packaged robot uses (the docs' porting page): a
free joint ``root`` on the ``pelvis`` body, a floor and a light, ``left_sole``/
``right_sole`` sites at the sole centers (z up, x forward), ``left_foot_collision``/
``right_foot_collision`` boxes as the soles' outlines (the feet's only contact geoms, or,
where the robot's contact spheres are given, as the G1's, the outline the support
polygon is taken from while the spheres touch the floor), a ``torso`` site, position
servos on every hinge (per-joint gains, rotor inertia and friction from
:class:`ezr.robots.drives.Drive`) whose torque limit is the joint's one effort figure,
no contacts between the robot's own bodies, and a ``stand`` keyframe solved by the
generic leg IK (:func:`stand_posture`).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ezr.errors import ConfigError
from ezr.planning.frames import rotation_vector
from ezr.robots.drives import MEASURED_DRIVES, Drive
from ezr.robots.registry import SIDES
from ezr.robots.sensors import add_sensors

if TYPE_CHECKING:
    import mujoco

__all__ = ["Feet", "assemble", "holding_ctrl", "stand_posture"]


@dataclass(frozen=True)
class Feet:
    """Where a robot's soles are, per side (``"left"``, ``"right"``).

    Attributes:
        body: the body the sole is on.
        center: the sole center in that body [m].
        half: half length and width of the sole rectangle [m].
        points: contact spheres (x, y, z, radius) in that body [m], the same for both
            sides; when given they are the foot's contacts and the sole box only its
            outline (no contact).
    """

    body: Mapping[str, str]
    center: Mapping[str, tuple[float, float, float]]
    half: Mapping[str, tuple[float, float]]
    points: tuple[tuple[float, float, float, float], ...] = field(default=())

    @classmethod
    def mirrored(
        cls,
        body: Mapping[str, str],
        center: tuple[float, float, float],
        half: tuple[float, float],
        points: tuple[tuple[float, float, float, float], ...] = (),
    ) -> Feet:
        """Both soles at the same place in their bodies (a symmetric foot)."""
        return cls(body, {s: center for s in SIDES}, {s: half for s in SIDES}, points)


def assemble(
    spec: mujoco.MjSpec,
    *,
    scene: bool,
    base: str,
    feet: Feet,
    torso: str,
    legs: Mapping[str, tuple[str, ...]],
    drive: Callable[[str, float], Drive],
    efforts: Mapping[str, float] | None = None,
    hold: bool = False,
    hip_ratio: float | Callable[[mujoco.MjModel], float] = 0.9,
) -> mujoco.MjModel:
    """Add the porting conventions' parts to a URDF robot and solve its ``stand`` key.

    ``drive(joint, effort)`` gives each hinge's servo and joint figures from its name and
    its effort limit [N·m]: ``efforts[joint]`` where given, else the URDF's; that one
    figure limits both the servo and the joint (MuJoCo's ``actuatorfrcrange``, which
    would otherwise clamp a servo raised past the URDF's figure). With ``hold`` the
    ``stand`` key's servo targets carry the standing torques (:func:`holding_ctrl`), for
    servos soft enough to sag. ``hip_ratio`` (a figure, or a rule that picks it from the
    model with its soles) sets the standing height (:func:`stand_posture`).
    """
    import mujoco

    efforts = efforts or {}
    spec.option.timestep = 0.001
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    if spec.body(base).name != "pelvis":
        spec.body(base).name = "pelvis"
    for geom in spec.geoms:  # the robot touches the floor only, never itself
        if geom.contype or geom.conaffinity:  # a collision geom (visual ones have 0, 0)
            geom.contype, geom.conaffinity = 1, 0
    for side in SIDES:
        foot = spec.body(feet.body[side])
        for geom in list(foot.geoms):  # the sole box is the foot's only contact
            if geom.contype or geom.conaffinity:
                spec.delete(geom)
        x, y, z = feet.center[side]
        foot.add_site(name=f"{side}_sole", pos=[x, y, z])
        box = 0 if feet.points else 1  # with contact points the box is the outline only
        foot.add_geom(
            name=f"{side}_foot_collision", type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[*feet.half[side], 0.005], pos=[x, y, z + 0.005], contype=box, conaffinity=0,
            rgba=[0.3, 0.3, 0.35, 1.0],
        )  # fmt: skip
        for i, (px, py, pz, radius) in enumerate(feet.points):
            foot.add_geom(
                name=f"{side}_foot_point{i}", type=mujoco.mjtGeom.mjGEOM_SPHERE,
                size=[radius, 0, 0], pos=[px, py, pz], contype=1, conaffinity=0,
            )  # fmt: skip
    spec.body(torso).add_site(name="torso")
    _add_servos(spec, drive, efforts)
    if scene:
        spec.worldbody.add_geom(
            name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0, 0, 0.05],
            contype=0, conaffinity=1, rgba=[0.35, 0.4, 0.45, 1.0],
        )  # fmt: skip
        spec.worldbody.add_light(pos=[0, 0, 3], dir=[0, 0, -1])
    add_sensors(spec, dict(feet.body))
    if hold:  # the drives are the real robot's: the hardware profile keeps them
        spec.add_numeric(name=MEASURED_DRIVES, data=[1.0])
    standing = spec.compile()
    ratio = hip_ratio(standing) if callable(hip_ratio) else hip_ratio
    qpos, _ = stand_posture(standing, legs, ratio)
    ctrl = holding_ctrl(standing, qpos) if hold else qpos[7:]
    spec.add_key(name="stand", qpos=qpos.tolist(), ctrl=ctrl.tolist())
    return spec.compile()


def _add_servos(
    spec: mujoco.MjSpec, drive: Callable[[str, float], Drive], efforts: Mapping[str, float]
) -> None:
    """A position servo on every hinge, its torque limit the joint's one effort figure."""
    import mujoco

    hinges = {j.name for j in spec.joints if j.type == mujoco.mjtJoint.mjJNT_HINGE}
    unknown = sorted(set(efforts) - hinges)
    if unknown:
        raise ConfigError(f"efforts name joints the robot does not have: {unknown}")
    for joint in spec.joints:
        if joint.type != mujoco.mjtJoint.mjJNT_HINGE:
            continue
        urdf_effort = float(joint.actfrcrange[1]) if joint.actfrcrange[1] > 0 else 50.0
        effort = float(efforts.get(joint.name, urdf_effort))
        if not effort > 0.0:
            raise ConfigError(f"efforts[{joint.name!r}]={effort!r} must be > 0 N·m")
        d = drive(joint.name, effort)
        # The URDF has no rotor inertia; a geared motor's reflected inertia keeps a stiff
        # servo on a light link (a wrist) stable at the 1 ms step.
        joint.armature = d.armature
        if d.damping:
            joint.damping = d.damping
        if d.frictionloss:
            joint.frictionloss = d.frictionloss
        joint.actfrclimited = mujoco.mjtLimited.mjLIMITED_TRUE
        joint.actfrcrange = [-effort, effort]
        act = spec.add_actuator(name=joint.name, target=joint.name)
        act.trntype = mujoco.mjtTrn.mjTRN_JOINT
        act.set_to_position(kp=d.kp, kv=d.kv)
        act.forcelimited = True
        act.forcerange = [-effort, effort]


def holding_ctrl(model: mujoco.MjModel, qpos: NDArray[np.float64]) -> NDArray[np.float64]:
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


def stand_posture(
    model: mujoco.MjModel,
    legs: Mapping[str, tuple[str, ...]],
    hip_ratio: float = 0.9,
    stride: float = 0.0,
) -> tuple[NDArray[np.float64], float]:
    """A standing posture, soles flat on the floor, knees bent, CoM over their middle.

    Solved with the generic leg IK (Gauss-Newton on the CoM, the pelvis height and both
    soles' poses) from a bent-knee guess, for a CoM height at which the hips are
    ``hip_ratio`` of the straight-leg height above the floor; with ``stride`` the left
    sole is half of it ahead of the CoM and the right half behind (a double support's
    stance).

    Returns:
        The (nq,) posture and its largest residual [m or rad].
    """
    import mujoco

    data = mujoco.MjData(model)
    guess = np.zeros(model.nq)
    guess[3] = 1.0
    bend = {2: -0.35, 3: 0.7, 4: -0.35}  # hip pitch, knee, ankle pitch
    for side in SIDES:
        for index, angle in bend.items():
            guess[model.jnt_qposadr[model.joint(legs[side][index]).id]] = angle
    mujoco.mj_kinematics(model, data)
    straight = -min(data.site(f"{s}_sole").xpos[2] for s in SIDES)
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
    targets = {
        "left": np.array([0.5 * stride, width / 2, 0.0]),
        "right": np.array([-0.5 * stride, -width / 2, 0.0]),
    }
    jp, jr = np.zeros((3, model.nv)), np.zeros((3, model.nv))
    q = guess.copy()
    worst = np.inf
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
            res += [data.site_xpos[site] - targets[side], rotation_vector(rot)]
            rows += [jp[:, dofs], jr[:, dofs]]
        r = np.concatenate([np.ravel(x) for x in res])
        worst = float(np.max(np.abs(r)))
        if worst < 1e-12:
            break
        dx = np.linalg.lstsq(np.vstack(rows), r, rcond=None)[0]
        q[0:3] -= dx[0:3]
        q[adr] -= dx[3:]
    return q, worst
