"""Feed-forward joint torques from the plan's inverse dynamics, as servo target offsets.

A position servo holds its joint at ``kp (target - q) - kv q̇``: to carry a load torque
``τ`` it must lag its target by ``τ / kp``, so a soft servo sags under the robot's
weight and the walk is not the one planned. Knowing the torques the planned motion
needs, the controller moves each target ahead by that lag:

1. **Inverse dynamics** of the planned motion on the controller's model (MuJoCo
   ``mj_inverse``: pelvis pose and joint angles, velocities and accelerations by central
   differences) gives the generalized forces ``f = M q̈ + c - f_passive`` (the model's
   own joint damping included).
2. **Contact wrenches.** The pelvis's six rows of ``f`` are what the floor must supply
   through the support soles: ``J_b^T w = f_b`` with ``J`` the soles' 6×nv Jacobians.
   In single support that fixes the support sole's wrench; in double support the
   weighted least-norm split puts each foot's share where the planned ZMP is between
   them (the share used by the stabilizer's foot force control).
3. **Joint torques** ``τ = f_j - J_j^T w`` and the servo offsets ``(τ + kv q̇) / kp``
   with the servo gains the robot runs (:attr:`Reference.servo_kp`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ezr.control.records import Reference
from ezr.errors import ConfigError

if TYPE_CHECKING:
    import mujoco

__all__ = ["InverseDynamics", "inverse_dynamics", "left_share", "servo_offsets"]

_FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class InverseDynamics:
    """The plan's inverse dynamics on the controller's model (arrays per control tick).

    Attributes:
        torque: (K, nj) joint torques, the reference's column order [N·m].
        wrench: (K, 2, 6) floor wrench on each sole (left, right) at its sole site,
            world axes: force, then moment [N, N·m].
        qvel: (K, nj) planned joint velocities [rad/s].
        sole_z: (K, 2, nj) each sole's (left, right) vertical Jacobian row over the
            joints, the reference's column order [m/rad].
        left_share: (K,) the left foot's share of the load the wrenches split
            (:func:`left_share`).
    """

    torque: _FloatArray
    wrench: _FloatArray
    qvel: _FloatArray
    sole_z: _FloatArray
    left_share: _FloatArray

    def rows(self, ticks: slice) -> InverseDynamics:
        """The dynamics at some ticks only."""
        return InverseDynamics(self.torque[ticks], self.wrench[ticks], self.qvel[ticks],
                               self.sole_z[ticks], self.left_share[ticks])  # fmt: skip


def _quat_rates(quat: _FloatArray, dt: float) -> _FloatArray:
    """Body-frame angular velocity from unit quaternions (w, x, y, z), central differences."""
    dq = np.gradient(quat, dt, axis=0)
    w, v = quat[:, :1], quat[:, 1:]
    dw, dv = dq[:, :1], dq[:, 1:]
    # ω_body = 2 (q* ⊗ q̇), vector part: w dv - dw v - v × dv
    return 2.0 * (w * dv - dw * v - np.cross(v, dv))


def left_share(ref: Reference) -> _FloatArray:
    """(K,) the left foot's share of the load: where the planned ZMP lies between the feet."""
    left, right = ref.foot_left[:, :2], ref.foot_right[:, :2]
    axis = left - right
    share = np.sum((ref.zmp - right) * axis, axis=1) / np.maximum(np.sum(axis**2, axis=1), 1e-12)
    share = np.clip(share, 0.0, 1.0)
    share[ref.support == 1] = 1.0
    share[ref.support == 2] = 0.0
    return share


def inverse_dynamics(
    model: mujoco.MjModel,
    ref: Reference,
    sole_sites: dict[str, str],
    dt: float | None = None,
    data: mujoco.MjData | None = None,
) -> InverseDynamics:
    """The joint torques and floor wrenches of the planned motion.

    Args:
        model: the controller's model of the robot (a free-floating pelvis, no floor).
        ref: the plan at the control ticks, with the pelvis pose.
        sole_sites: the sole site of each foot, by side (``left``, ``right``).
        dt: the step of the differences [s] (default: the reference's first two ticks').
        data: ``model``'s data to compute in (default: a new one).

    Raises:
        ConfigError: the model's root is not a free joint or a joint of the plan is not
            in the model.
    """
    import mujoco

    if model.njnt == 0 or model.jnt_type[0] != mujoco.mjtJoint.mjJNT_FREE:
        raise ConfigError("feed-forward torques need a model with a free-floating root")
    try:
        joints = [model.joint(name).id for name in ref.joint_names]
    except KeyError as exc:
        raise ConfigError(f"plan joint {exc} is not a joint of the controller's model") from None
    qadr = model.jnt_qposadr[joints]
    vadr = model.jnt_dofadr[joints]
    n = ref.t.shape[0]
    dt = float(ref.t[1] - ref.t[0]) if dt is None else dt
    qpos = np.tile(model.qpos0, (n, 1))
    qpos[:, 0:3] = ref.base_pos
    qpos[:, 3:7] = ref.base_quat
    qpos[:, qadr] = ref.q
    qvel = np.zeros((n, model.nv))
    qvel[:, 0:3] = np.gradient(ref.base_pos, dt, axis=0)
    qvel[:, 3:6] = _quat_rates(ref.base_quat, dt)
    qvel[:, vadr] = np.gradient(ref.q, dt, axis=0)
    qacc = np.gradient(qvel, dt, axis=0)

    sites = [model.site(sole_sites[side]).id for side in ("left", "right")]
    data = mujoco.MjData(model) if data is None else data
    force = np.empty((n, model.nv))
    jac = np.empty((n, 2, 6, model.nv))
    # The data's arrays and the functions looked up once: the loop is a tenth of a
    # second of Python around MuJoCo's calls on a 20-step plan.
    pos, vel, acc, frc = data.qpos, data.qvel, data.qacc, data.qfrc_inverse
    inverse, jac_site = mujoco.mj_inverse, mujoco.mj_jacSite
    (left, right), left_jac, right_jac = sites, jac[:, 0], jac[:, 1]
    for k in range(n):
        pos[:], vel[:], acc[:] = qpos[k], qvel[k], qacc[k]
        inverse(model, data)
        force[k] = frc
        jac_site(model, data, left_jac[k, :3], left_jac[k, 3:], left)
        jac_site(model, data, right_jac[k, :3], right_jac[k, 3:], right)

    # Weighted least norm: w = W Aᵀ (A W Aᵀ)⁻¹ f_b with A = [J_L,bᵀ  J_R,bᵀ] (6 × 12).
    share = left_share(ref)
    weights = np.repeat(np.stack([share, 1.0 - share], axis=1), 6, axis=1)  # (K, 12)
    a = np.concatenate([jac[:, 0, :, :6], jac[:, 1, :, :6]], axis=1).transpose(0, 2, 1)
    awa = np.einsum("kij,kj,klj->kil", a, weights, a)
    y = np.linalg.solve(awa, force[:, :6, None])[..., 0]
    wrench = (weights * np.einsum("kij,ki->kj", a, y)).reshape(n, 2, 6)
    generalized = np.einsum("kfin,kfi->kn", jac, wrench)  # Σ Jᵀ w
    torque = (force - generalized)[:, vadr]
    return InverseDynamics(torque=torque, wrench=wrench, qvel=qvel[:, vadr],
                           sole_z=jac[:, :, 2][:, :, vadr], left_share=share)  # fmt: skip


def servo_offsets(dynamics: InverseDynamics, ref: Reference) -> _FloatArray:
    """(K, nj) the servo target offsets ``(τ + kv q̇) / kp`` that carry the planned torques.

    Joints without a servo (``kp = 0``) get none.
    """
    kp, kv = np.asarray(ref.servo_kp, dtype=float), np.asarray(ref.servo_kv, dtype=float)
    driven = kp > 0.0
    out = np.zeros_like(dynamics.torque)
    load = dynamics.torque + kv * dynamics.qvel
    out[:, driven] = load[:, driven] / kp[driven]
    return out
