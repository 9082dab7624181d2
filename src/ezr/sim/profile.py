"""Simulation profiles: the simulated robot as planned (``ideal``) or hardware-like.

The controller and the planner always use the nominal model; a profile changes only the
simulated robot and what its sensors deliver. ``hardware`` is the ``ideal`` model with:

==========================  ==========================================================
servo stiffness             a quarter of the model's (``kp`` and the servo's damping
                            ``kv`` both ×0.25): a harmonic drive and its compliance
                            rather than an ideal position source
joint damping               +0.5 N·m·s/rad on every hinge (viscous gear losses)
joint friction              0.5 N·m dry friction on every hinge (``frictionloss``)
                            (these three not where the model's drives are the real
                            robot's published figures, the G1's:
                            :data:`ezr.robots.drives.MEASURED_DRIVES`)
sensor delay                1 ms (one control tick) on every sensor, on top of the
                            physics step's own
encoder noise               0.0002 rad (≈ a 15-bit absolute encoder on the joint side)
IMU noise                   orientation 0.002 rad per quaternion component, gyro 0.01
                            rad/s, accelerometer 0.05 m/s² (a MEMS IMU after its
                            filter)
F/T noise                   1 N and 0.1 N·m (a strain-gauge ankle sensor)
mass error                  each link's mass and inertia ×(1 + u), u uniform in ±5 %
CoM error                   each link's CoM moved by up to ±5 % of its size (the
                            distance to its farthest child joint, at least 5 cm) on
                            each axis
foot contact                softer: time constant 0.02 → 0.03 s, damping ratio 1 → 0.7
                            (a rubber sole)
==========================  ==========================================================

All random draws come from ``numpy.random.default_rng(seed)``: the same seed gives
bit-identical runs.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ezr.errors import ConfigError
from ezr.params.loop import PROFILES
from ezr.robots.drives import MEASURED_DRIVES

if TYPE_CHECKING:
    import mujoco

__all__ = [
    "HARDWARE",
    "IDEAL",
    "Profile",
    "backlash_ctrl",
    "foot_contact_geoms",
    "get_profile",
    "measured_drives",
    "scale_servos",
    "simulated_model",
]


@dataclass(frozen=True)
class Profile:
    """How the simulated robot and its sensors differ from the nominal model.

    Attributes:
        name: ``ideal`` or ``hardware``.
        servo_scale: factor on every position servo's stiffness and damping.
        joint_damping: viscous damping added to every hinge [N·m·s/rad].
        joint_friction: dry friction of every hinge [N·m].
        delay_ticks: sensor delay in control ticks (1 ms each), beyond the physics step.
        encoder_noise_rad: encoder noise, standard deviation [rad].
        quat_noise: noise on each IMU quaternion component (renormalized) [-].
        gyro_noise_rps: gyro noise [rad/s].
        accel_noise_mps2: accelerometer noise [m/s²].
        force_noise_n: F/T force noise [N].
        torque_noise_nm: F/T torque noise [N·m].
        mass_error: links' mass and inertia scaled by ``1 + u``, ``|u| ≤ mass_error``.
        com_error: links' CoM moved by up to this share of the link's size, per axis.
        contact_timeconst_s: the feet's contact time constant (MuJoCo ``solref[0]``)
            [s]; 0 keeps the model's.
        contact_dampratio: its damping ratio (``solref[1]``).
        backlash_rad: the gears' backlash, the whole gap [rad]: the servo acts on its
            position error only past ±half of it (:func:`backlash_ctrl`); 0 for none.
        joint_compliance_rad_per_nm: the gears' compliance, 1 / stiffness [rad/(N·m)]:
            each servo drives its motor and the motor the joint through a spring
            (:class:`ezr.sim.elastic.ElasticJoints`); 0 for rigid gears.
    """

    name: str
    servo_scale: float = 1.0
    joint_damping: float = 0.0
    joint_friction: float = 0.0
    delay_ticks: int = 0
    encoder_noise_rad: float = 0.0
    quat_noise: float = 0.0
    gyro_noise_rps: float = 0.0
    accel_noise_mps2: float = 0.0
    force_noise_n: float = 0.0
    torque_noise_nm: float = 0.0
    mass_error: float = 0.0
    com_error: float = 0.0
    contact_timeconst_s: float = 0.0
    contact_dampratio: float = 1.0
    backlash_rad: float = 0.0
    joint_compliance_rad_per_nm: float = 0.0

    @property
    def noisy(self) -> bool:
        """Whether the sensors get noise."""
        return any(
            v > 0.0
            for v in (self.encoder_noise_rad, self.quat_noise, self.gyro_noise_rps,
                      self.accel_noise_mps2, self.force_noise_n, self.torque_noise_nm)
        )  # fmt: skip


IDEAL = Profile(name="ideal")
HARDWARE = Profile(
    name="hardware",
    servo_scale=0.25,
    joint_damping=0.5,
    joint_friction=0.5,
    delay_ticks=1,
    encoder_noise_rad=2e-4,
    quat_noise=2e-3,
    gyro_noise_rps=0.01,
    accel_noise_mps2=0.05,
    force_noise_n=1.0,
    torque_noise_nm=0.1,
    mass_error=0.05,
    com_error=0.05,
    contact_timeconst_s=0.03,
    contact_dampratio=0.7,
)
_BY_NAME = {"ideal": IDEAL, "hardware": HARDWARE}


def get_profile(name: str) -> Profile:
    """A profile by name.

    Raises:
        ConfigError: no profile of that name.
    """
    try:
        return _BY_NAME[name]
    except KeyError:
        raise ConfigError(
            f"profile={name!r} is not valid: use one of {', '.join(PROFILES)}"
        ) from None


def backlash_ctrl(
    ctrl: np.ndarray, q: np.ndarray, half_gap: float
) -> np.ndarray:  # fmt: skip
    """Servo targets that act through a backlash of ±``half_gap`` [rad] about the joints ``q``.

    A position servo pushes with ``kp (target − q)``; through gears with backlash the motor
    drives the joint only once the gap is closed, so the error it acts on is the target's
    distance beyond ``±half_gap``: ``q + sign(e) max(|e| − half_gap, 0)``, ``e = target − q``.
    Applied at every control tick (the servo's damping is kept).
    """
    error = ctrl - q
    return q + np.sign(error) * np.maximum(np.abs(error) - half_gap, 0.0)


def scale_servos(model: mujoco.MjModel, factor: float) -> None:
    """Scale every position servo's stiffness and damping by ``factor``, in place.

    A position servo's force is ``kp (target - q) - kv q̇``: ``gainprm[0] = kp`` and
    ``biasprm = (0, -kp, -kv)``.
    """
    model.actuator_gainprm[:, 0] *= factor
    model.actuator_biasprm[:, 1] *= factor
    model.actuator_biasprm[:, 2] *= factor


def measured_drives(model: mujoco.MjModel) -> bool:
    """Whether the model's drives are the real robot's (``MEASURED_DRIVES``, ezr.robots.drives)."""
    import mujoco

    return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_NUMERIC, MEASURED_DRIVES) >= 0


def simulated_model(
    model: mujoco.MjModel, profile: Profile, rng: np.random.Generator
) -> mujoco.MjModel:
    """A copy of the nominal model changed as the profile says (the model itself if ideal).

    Args:
        model: the nominal scene.
        profile: the profile.
        rng: the random draws (mass and CoM errors; drawn first, before any noise).
    """
    import mujoco

    if profile == IDEAL:
        return model
    m = copy.copy(model)
    hinge = m.jnt_type == mujoco.mjtJoint.mjJNT_HINGE
    dofs = m.jnt_dofadr[hinge]
    if not measured_drives(m):  # else they are the real robot's already
        m.dof_damping[dofs] += profile.joint_damping
        m.dof_frictionloss[dofs] += profile.joint_friction
        scale_servos(m, profile.servo_scale)
    n = m.nbody
    scale = 1.0 + rng.uniform(-profile.mass_error, profile.mass_error, n)
    shift = rng.uniform(-profile.com_error, profile.com_error, (n, 3))
    size = np.full(n, 0.05)
    for b in range(1, n):
        parent = int(m.body_parentid[b])
        if parent > 0:
            size[parent] = max(size[parent], float(np.linalg.norm(m.body_pos[b])))
    for b in range(1, n):
        if m.body_mass[b] > 0.0:
            m.body_mass[b] *= scale[b]
            m.body_inertia[b] *= scale[b]
            m.body_ipos[b] += shift[b] * size[b]
    if profile.contact_timeconst_s > 0.0:
        for side in ("left", "right"):
            for g in foot_contact_geoms(m, side):
                m.geom_solref[g] = (profile.contact_timeconst_s, profile.contact_dampratio)
    mujoco.mj_setConst(m, mujoco.MjData(m))
    return m


def foot_contact_geoms(model: mujoco.MjModel, side: str) -> list[int]:
    """The ids of the geoms by which the ``side`` foot touches the floor.

    Its sole box ``<side>_foot_collision``, or, where the box is only the sole's outline
    (``contype`` 0, as the G1's), the contact geoms on the box's body (its contact
    spheres).

    Raises:
        KeyError: the model has no ``<side>_foot_collision`` geom.
    """
    box = model.geom(f"{side}_foot_collision")
    if model.geom_contype[box.id]:
        return [int(box.id)]
    body = model.geom_bodyid[box.id]
    return [g for g in range(model.ngeom) if model.geom_bodyid[g] == body and model.geom_contype[g]]
