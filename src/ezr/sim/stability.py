"""Whether the simulated servos can be integrated at the model's timestep at all.

A position servo is a spring ``τ = kp (q_ref − q)`` on its joint. MuJoCo's integrators
(``implicitfast`` included) treat velocity terms implicitly but springs explicitly, and
semi-implicit Euler of an undamped oscillator is stable only while ``ω h < 2``, ``ω``
its natural frequency and ``h`` the timestep. For the whole robot the frequencies are
those of the generalised eigenproblem ``K v = ω² M v``, ``K`` the servos' stiffness on
their joints and ``M`` the joint-space inertia at the standing posture. Past the limit
the motion blows up or chatters against the floor (a walk "airborne" for seconds that
the fall detector would not call a fall): :func:`check_servo_stability` refuses it
before the first step.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import scipy.linalg

from ezr.errors import SimulationError

if TYPE_CHECKING:
    import mujoco

__all__ = ["STABILITY_LIMIT", "check_servo_stability", "servo_frequency_step"]

#: ``ω h`` above which semi-implicit Euler of a spring diverges.
STABILITY_LIMIT = 2.0


def servo_frequency_step(model: mujoco.MjModel, qpos: np.ndarray) -> tuple[float, str]:
    """The largest ``ω h`` of the servo springs and the joint that dominates its mode.

    Args:
        model: the simulated model (its position servos, timestep and inertia).
        qpos: (nq,) the posture the inertia is taken at (the standing keyframe) [m, rad].

    Returns:
        ``ω_max · timestep`` [-] and the name of the joint with the largest share of that
        mode's motion.
    """
    import mujoco

    data = mujoco.MjData(model)
    data.qpos[:] = qpos
    mujoco.mj_forward(model, data)
    inertia = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, inertia)
    stiffness = np.zeros(model.nv)
    for a in range(model.nu):
        if model.actuator_trntype[a] != mujoco.mjtTrn.mjTRN_JOINT:
            continue
        dof = int(model.jnt_dofadr[model.actuator_trnid[a, 0]])
        stiffness[dof] += max(0.0, float(model.actuator_gainprm[a, 0]))
    if not np.any(stiffness):
        return 0.0, ""
    values, vectors = scipy.linalg.eigh(np.diag(stiffness), inertia)
    k = int(np.argmax(values))
    dof = int(np.argmax(np.abs(vectors[:, k])))
    joint = model.joint(int(model.dof_jntid[dof])).name
    return float(np.sqrt(max(values[k], 0.0)) * model.opt.timestep), joint


def check_servo_stability(model: mujoco.MjModel, qpos: np.ndarray) -> None:
    """Refuse servos too stiff for the timestep (see the module docstring).

    Raises:
        SimulationError: ``ω h`` is at least :data:`STABILITY_LIMIT`; the message names
            the joint, the value and what to change.
    """
    step, joint = servo_frequency_step(model, qpos)
    if step >= STABILITY_LIMIT:
        raise SimulationError(
            f"the servos are too stiff for the timestep: their fastest mode (mostly joint "
            f"{joint}) has omega*h={step:.2f} at timestep={model.opt.timestep:g} s, and the "
            f"integration diverges from omega*h={STABILITY_LIMIT:g} on; lower the servo "
            "stiffness (perturb.servo_scale, the profile's servo_scale) or the timestep"
        )
