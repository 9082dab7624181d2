"""Series-elastic joints: a harmonic drive's flexspline between the servo's motor and the link.

A position servo on a stiff gear train drives the joint itself: ``τ = kp (target − q) −
kv q̇`` with the rotor's inertia reflected on the joint (MuJoCo's ``armature``). Through
an elastic gear (a harmonic drive's flexspline, stiffness ``k`` = 1 / compliance) the
servo drives its **motor**, whose angle ``θ`` it measures, and the joint is pulled by the
spring only::

    J θ̈ = kp (target − θ) − kv θ̇ − k (θ − q) − c (θ̇ − q̇)       (the motor, J the armature)
    τ   = k (θ − q) + c (θ̇ − q̇)                                (on the joint)

(the actuator's force range limits that torque on the joint), with the spring's damping
``c = 2 ζ √(k J)``, ``ζ`` = :data:`DAMPING_RATIO`. The motor's equation is linear: over
one physics step, with the joint's angle and rate held, it is advanced exactly (stable
however stiff the servo). The simulated model's actuators become the spring: their gain
``k`` and damping ``c``, their target the motor's ``θ + (c / k) θ̇``. The motor's
inertia ``J`` is the joint's ``armature`` (the rotor's, reflected), which the joint also
keeps: a light link (a foot) on a stiff spring would otherwise move too fast for the
physics step, and the rigid model has it there too. The physics step is shortened so the
motor and the joint trade the spring's force often enough (:data:`COUPLING_STEP`). The
joint's own damping and friction stay on the joint. The sensors (the stabilizer's
encoders) read the joint, not the motor; the stabilizer is told the servo and spring in
series, ``kp k / (kp + k)``, as the joint's stiffness.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ezr.errors import ConfigError

if TYPE_CHECKING:
    import mujoco

    from ezr.sim.profile import Profile

__all__ = ["COUPLING_STEP", "DAMPING_RATIO", "STIFFEST_NM_PER_RAD", "ElasticJoints", "GearTrain"]

_FloatArray = NDArray[np.float64]

#: The motor and the joint exchange the spring's force once per physics step: the step is
#: at most this share of the fastest motor-joint mode's period over 2π [rad]. Measured on
#: MARI-3's walk: at 10,000 and 3,333 N·m/rad the torso's angles move by 0.1° from 0.2 to
#: 0.05; at 100,000 N·m/rad the walk falls at 0.2 and 0.1 and walks at 0.05 (40 steps a
#: millisecond), so gears stiffer than :data:`STIFFEST_NM_PER_RAD` are refused.
COUPLING_STEP = 0.2
#: The stiffest gear simulated [N·m/rad] (compliance 2e-5 rad/(N·m)).
STIFFEST_NM_PER_RAD = 5e4
#: The flexspline's damping ratio (its hysteresis loss taken as viscous), reasoned: a
#: harmonic drive's torsional hysteresis dissipates a few to ten per cent a cycle.
DAMPING_RATIO = 0.1


class ElasticJoints:
    """The motors behind a model's position servos, through elastic gears (module docstring).

    Args:
        model: the simulated model (a copy: its actuators become the springs, and its
            timestep is shortened so that the motor and the joint trade the spring's
            force within :data:`COUPLING_STEP` radians of their fastest mode, in place).
        compliance_rad_per_nm: every gear's compliance, 1 / stiffness [rad/(N·m)], at least
            1 / :data:`STIFFEST_NM_PER_RAD`.
        control_dt: the control period, which the physics steps divide [s].

    Raises:
        ConfigError: the compliance is below that, an actuator is not a position servo on
            a hinge, or its joint has no rotor inertia (armature) to give the motor.
    """

    def __init__(
        self, model: mujoco.MjModel, compliance_rad_per_nm: float, control_dt: float
    ) -> None:
        import mujoco
        from scipy.linalg import expm

        if not compliance_rad_per_nm >= 1.0 / STIFFEST_NM_PER_RAD:
            raise ConfigError(
                f"joint compliance {compliance_rad_per_nm} rad/(N·m) is not valid: use at "
                f"least {1.0 / STIFFEST_NM_PER_RAD:g} (gears up to {STIFFEST_NM_PER_RAD:g} "
                "N·m/rad; stiffer ones are the rigid gears, compliance 0)"
            )
        joints = model.actuator_trnid[:, 0]
        if np.any(model.actuator_trntype != mujoco.mjtTrn.mjTRN_JOINT) or np.any(
            model.jnt_type[joints] != mujoco.mjtJoint.mjJNT_HINGE
        ):
            raise ConfigError("elastic joints need every actuator to drive a hinge")
        self.dofs = model.jnt_dofadr[joints]
        self.qadr = model.jnt_qposadr[joints]
        kp = model.actuator_gainprm[:, 0].copy()
        kv = -model.actuator_biasprm[:, 2].copy()
        inertia = model.dof_armature[self.dofs].copy()
        if np.any(kp <= 0.0) or np.any(inertia <= 0.0):
            raise ConfigError(
                "elastic joints need position servos (kp > 0) on joints with a rotor "
                "inertia (armature > 0)"
            )
        k = np.full(kp.shape, 1.0 / compliance_rad_per_nm)
        c = 2.0 * DAMPING_RATIO * np.sqrt(k * inertia)
        # Motor and joint (which keeps the armature) on the spring: at most √(2k/J) [rad/s].
        fastest = float(np.max(np.sqrt(2.0 * k / inertia)))
        steps = max(round(control_dt / model.opt.timestep), math.ceil(
            fastest * control_dt / COUPLING_STEP))  # fmt: skip
        model.opt.timestep = dt = control_dt / steps
        self.stiffness, self.damping = k, c
        # The motor's state x = (θ, θ̇) advances as x' = Φ x + Γ u over a step in which the
        # joint holds its angle and rate, u = kp·target + k q + c q̇: Φ and Γ are blocks of
        # the exponential of the system with its (constant) input appended.
        system = np.zeros((kp.size, 3, 3))
        system[:, 0, 1] = 1.0
        system[:, 1, 0] = -(kp + k) / inertia
        system[:, 1, 1] = -(kv + c) / inertia
        system[:, 1, 2] = 1.0 / inertia
        blocks = np.stack([expm(m * dt) for m in system])
        self._phi, self._gamma = blocks[:, :2, :2], blocks[:, :2, 2]
        self._kp = kp
        #: The joints' stiffness, servo and spring in series [N·m/rad].
        self.series_kp = kp * k / (kp + k)
        self.state = np.zeros((kp.size, 2))
        model.actuator_gainprm[:, 0] = k
        model.actuator_biasprm[:, 1] = -k
        model.actuator_biasprm[:, 2] = -c

    def reset(self, angles: _FloatArray) -> None:
        """The motors at rest at ``angles`` (one per actuator) [rad]."""
        self.state[:, 0] = angles
        self.state[:, 1] = 0.0

    def __call__(self, target: _FloatArray, data: mujoco.MjData) -> _FloatArray:
        """Advance the motors one physics step toward the servos' ``target``.

        Returns the actuators' targets (the springs' other ends) for that step.
        """
        q, qd = data.qpos[self.qadr], data.qvel[self.dofs]
        u = self._kp * target + self.stiffness * q + self.damping * qd
        self.state = np.einsum("jab,jb->ja", self._phi, self.state) + self._gamma * u[:, None]
        result: _FloatArray = self.state[:, 0] + self.damping / self.stiffness * self.state[:, 1]
        return result


class GearTrain:
    """What the servos' targets become through the profile's gears.

    Backlash (the servo acting past half the gap, :func:`ezr.sim.profile.backlash_ctrl`),
    then elastic gears (:class:`ElasticJoints`); rigid gears without backlash pass the
    targets on as they are. Called once per control period, then :meth:`substep` before
    each further physics step of the period.
    """

    def __init__(self, model: mujoco.MjModel, profile: Profile, control_dt: float) -> None:
        self.half_gap = profile.backlash_rad / 2
        self.qadr = model.jnt_qposadr[model.actuator_trnid[:, 0]]
        compliance = profile.joint_compliance_rad_per_nm
        self.motors = ElasticJoints(model, compliance, control_dt) if compliance else None
        self._target = np.zeros(model.nu)

    def servo_kp(self, model: mujoco.MjModel) -> _FloatArray:
        """The stiffness each actuated joint is held with [N·m/rad]."""
        return model.actuator_gainprm[:, 0] if self.motors is None else self.motors.series_kp

    def reset(self, ctrl: _FloatArray) -> None:
        """The motors at rest at the first targets."""
        self._target = np.array(ctrl)
        if self.motors is not None:
            self.motors.reset(ctrl)

    def __call__(self, ctrl: _FloatArray, data: mujoco.MjData) -> _FloatArray:
        """The actuators' targets for the first physics step of this control period."""
        from ezr.sim.profile import backlash_ctrl

        if self.half_gap:
            ctrl = backlash_ctrl(ctrl, data.qpos[self.qadr], self.half_gap)
        self._target = np.array(ctrl)  # a copy: ``ctrl`` may be the data's, rewritten next
        return ctrl if self.motors is None else self.motors(ctrl, data)

    def substep(self, data: mujoco.MjData) -> _FloatArray:
        """The actuators' targets for the next physics step of the same control period."""
        return self._target if self.motors is None else self.motors(self._target, data)
