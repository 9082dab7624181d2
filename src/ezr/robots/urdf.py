"""Real humanoids from URDF (the ``example-robot-data`` package), assembled for MuJoCo.

MuJoCo's URDF import gives a fixed-base tree of collision geoms. :func:`build_g1` adds
what the walk needs, with :class:`mujoco.MjSpec`, under the names every packaged robot
uses (the porting conventions, see the README): a free joint ``root`` on the ``pelvis``
body, a floor and a light, ``left_sole``/``right_sole`` sites at the sole centers (z up,
x forward), ``left_foot_collision``/``right_foot_collision`` boxes as the feet's only
contact geoms, a ``torso`` site, position servos on every hinge whose torque limits are
the URDF's effort limits, no contacts between the robot's own bodies, and a ``stand``
keyframe solved by the generic leg IK (:mod:`ezr.robots.leg_ik`).

This module is in progress (issue 9): the G1 model is assembled and stands; it is not in
the registry yet, because the planner's defaults for it and a walk in closed loop are
not done.
"""

from __future__ import annotations

from importlib import metadata
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ezr.errors import ConfigError

if TYPE_CHECKING:
    import mujoco

__all__ = ["G1_LEGS", "build_g1", "example_robot_data"]

#: The G1's leg joints in the registry's order: hip yaw, roll, pitch, knee, ankle pitch,
#: ankle roll.
G1_LEGS = {
    side: tuple(
        f"{side}_{j}_joint"
        for j in ("hip_yaw", "hip_roll", "hip_pitch", "knee", "ankle_pitch", "ankle_roll")
    )
    for side in ("right", "left")
}
#: The G1 sole: the rectangle of its four contact spheres in the ankle-roll link [m].
_G1_SOLE_CENTER = (0.035, 0.0, -0.035)
_G1_SOLE_HALF = (0.09, 0.03)
#: Servo stiffness per newton-metre of effort limit [1/rad] and damping ratio to it [s].
_KP_PER_NM = 300.0
_KV_PER_KP = 0.02
#: Reflected rotor inertia given to every hinge [kg m^2].
_ARMATURE = 0.03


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


def _urdf_spec(relative: str) -> mujoco.MjSpec:
    import mujoco

    root = example_robot_data()
    text = (root / relative).read_text(encoding="utf-8")
    text = text.replace("package://example-robot-data/", f"{root}/")
    return mujoco.MjSpec.from_string(text)


def build_g1(scene: bool = True) -> mujoco.MjModel:
    """The Unitree G1 (29 DOF, ``g1_29dof_rev_1_0.urdf``), assembled for the walk.

    Args:
        scene: with the floor and the light (else the bare robot, still free-floating).

    Returns:
        The compiled model, with its ``stand`` keyframe.
    """
    import mujoco

    spec = _urdf_spec("robots/g1_description/urdf/g1_29dof_rev_1_0.urdf")
    spec.option.timestep = 0.001
    pelvis = spec.body("pelvis")
    pelvis.add_freejoint(name="root")
    for geom in spec.geoms:  # the robot touches the floor only, never itself
        geom.contype, geom.conaffinity = 1, 0
    for side in ("left", "right"):
        foot = spec.body(f"{side}_ankle_roll_link")
        for geom in list(foot.geoms):
            if geom.type == mujoco.mjtGeom.mjGEOM_SPHERE:
                spec.delete(geom)
        x, y, z = _G1_SOLE_CENTER
        foot.add_site(name=f"{side}_sole", pos=[x, y, z])
        foot.add_geom(
            name=f"{side}_foot_collision", type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[*_G1_SOLE_HALF, 0.005], pos=[x, y, z + 0.005], contype=1, conaffinity=0,
            rgba=[0.3, 0.3, 0.35, 1.0],
        )  # fmt: skip
    spec.body("torso_link").add_site(name="torso")
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    for joint in spec.joints:
        if joint.type != mujoco.mjtJoint.mjJNT_HINGE:
            continue
        # The URDF has no rotor inertia; a geared motor's reflected inertia keeps a stiff
        # servo on a light link (a wrist) stable at the 1 ms step.
        joint.armature = _ARMATURE
        effort = float(joint.actfrcrange[1]) if joint.actfrcrange[1] > 0 else 50.0
        act = spec.add_actuator(name=joint.name, target=joint.name)
        act.trntype = mujoco.mjtTrn.mjTRN_JOINT
        kp = _KP_PER_NM * effort
        act.set_to_position(kp=kp, kv=_KV_PER_KP * kp)
        act.forcelimited = True
        act.forcerange = [-effort, effort]
    if scene:
        spec.worldbody.add_geom(
            name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0, 0, 0.05],
            contype=0, conaffinity=1, rgba=[0.35, 0.4, 0.45, 1.0],
        )  # fmt: skip
        spec.worldbody.add_light(pos=[0, 0, 3], dir=[0, 0, -1])
    model = spec.compile()
    qpos = _stand(model)
    key = spec.add_key(name="stand", qpos=qpos.tolist(), ctrl=qpos[7:].tolist())
    del key
    return spec.compile()


def _stand(model: mujoco.MjModel, hip_ratio: float = 0.9) -> np.ndarray:
    """A standing posture: soles flat on the floor, knees bent, CoM over their middle.

    Solved with the generic leg IK from a bent-knee guess, for a CoM height at which the
    hips are ``hip_ratio`` of the straight-leg height above the floor.
    """
    import mujoco

    from ezr.robots.leg_ik import _rotation_error

    data = mujoco.MjData(model)
    guess = np.zeros(model.nq)
    guess[3] = 1.0
    bend = {"hip_pitch": -0.35, "knee": 0.7, "ankle_pitch": -0.35}
    for side in ("left", "right"):
        for j, angle in bend.items():
            guess[model.jnt_qposadr[model.joint(f"{side}_{j}_joint").id]] = angle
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
    legs = [*G1_LEGS["right"], *G1_LEGS["left"]]
    adr = np.array([model.jnt_qposadr[model.joint(n).id] for n in legs])
    dofs = np.array([0, 1, 2, *[model.jnt_dofadr[model.joint(n).id] for n in legs]])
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
