"""The ZMP of the whole multibody robot for a given motion, by MuJoCo inverse dynamics.

The motion (pelvis pose and joint angles over time) is differentiated numerically (central
differences, quaternions through ``mj_differentiatePos``) and ``mj_inverse`` is run with
contacts and all other constraints disabled. The six generalized forces of the free joint
``root`` are then the total external wrench the floor must supply:

* ``qfrc_inverse[0:3]`` is the force ``f`` in world axes, acting at the pelvis origin ``o``;
* ``qfrc_inverse[3:6]`` is the moment about ``o`` in the *pelvis* frame (the free joint's
  rotational dofs are body-frame axes), rotated here into world axes: ``tau_o = R f_rot``.

The ZMP on the floor plane z = 0 is the point ``p`` where the wrench has no horizontal
moment: ``tau_o + (o - p) x f`` has zero x and y components, so

    p_x = o_x - (tau_oy + o_z f_x) / f_z,    p_y = o_y + (tau_ox - o_z f_y) / f_z.

Gravity acts at the CoM ``c``, so the rate of the centroidal angular momentum is the
moment of the floor wrench about the CoM: ``dL/dt = tau_o + (o - c) x f``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ezr.errors import SimulationError

if TYPE_CHECKING:
    import mujoco

__all__ = ["MultibodyZmp", "NoZmpError", "ZmpError", "motion_derivatives", "multibody_zmp"]

_FloatArray = NDArray[np.float64]

#: Smallest vertical floor force for which a ZMP is defined [N].
_MIN_FZ_N = 1e-6


class NoZmpError(SimulationError):
    """The motion needs the floor to pull (f_z <= 0): it has no ZMP."""


@dataclass(frozen=True)
class ZmpError:
    """ZMP error statistics over the selected samples.

    Attributes:
        rms_m: (2,) root-mean-square error in x and y [m].
        max_m: (2,) largest absolute error in x and y [m].
        rms_norm_m: RMS of the planar error norm [m].
        max_norm_m: largest planar error norm [m].
        count: number of samples compared.
    """

    rms_m: _FloatArray
    max_m: _FloatArray
    rms_norm_m: float
    max_norm_m: float
    count: int


@dataclass(frozen=True)
class MultibodyZmp:
    """The multibody ZMP and its companions for every sample of a motion.

    Attributes:
        t: (N,) sample times [s].
        zmp: (N, 2) ZMP on the floor plane z = 0, world frame [m].
        force: (N, 3) total floor force ``m (c'' - g)``, world frame [N].
        moment: (N, 3) floor moment about the world origin, world axes [N·m].
        angmom_rate: (N, 3) rate of the centroidal angular momentum, world axes [N·m].
        com: (N, 3) whole-body CoM, world frame [m].
        support: (N,) support labels as given by the caller.
        zmp_support: (N, 2) ZMP relative to the support sole center: the right sole for
            ``"right"``, the left for ``"left"``, their midpoint otherwise [m].
    """

    t: _FloatArray
    zmp: _FloatArray
    force: _FloatArray
    moment: _FloatArray
    angmom_rate: _FloatArray
    com: _FloatArray
    support: NDArray[np.str_]
    zmp_support: _FloatArray

    def error(self, zmp_ref: ArrayLike, mask: ArrayLike | None = None) -> ZmpError:
        """RMS and largest error of the ZMP against a reference.

        Args:
            zmp_ref: (N, 2) reference ZMP in the world frame [m].
            mask: (N,) boolean selection of the samples to compare (all when omitted),
                e.g. to leave out the finite-difference end samples.

        Returns:
            The error statistics.

        Raises:
            SimulationError: shapes do not match or no sample is selected.
        """
        ref = np.asarray(zmp_ref, dtype=float)
        n = self.zmp.shape[0]
        if ref.shape != (n, 2):
            raise SimulationError(f"zmp_ref has shape {ref.shape}: expected ({n}, 2)")
        sel = np.ones(n, dtype=bool) if mask is None else np.asarray(mask, dtype=bool)
        if sel.shape != (n,):
            raise SimulationError(f"mask has shape {sel.shape}: expected ({n},)")
        if not sel.any():
            raise SimulationError("mask selects no sample: expected at least one True")
        err = self.zmp[sel] - ref[sel]
        norm = np.linalg.norm(err, axis=1)
        return ZmpError(
            rms_m=np.sqrt(np.mean(err**2, axis=0)),
            max_m=np.max(np.abs(err), axis=0),
            rms_norm_m=float(np.sqrt(np.mean(norm**2))),
            max_norm_m=float(norm.max()),
            count=int(sel.sum()),
        )


def motion_derivatives(
    model: mujoco.MjModel, t: _FloatArray, qpos: _FloatArray
) -> tuple[_FloatArray, _FloatArray]:
    """Generalized velocities and accelerations of a sampled motion.

    Central differences on a possibly non-uniform grid (second order where uniform),
    with ``mj_differentiatePos`` for the free joint's quaternion; one-sided at the ends
    (the end accelerations repeat their neighbours).

    Args:
        model: the model.
        t: (N,) strictly increasing times [s], N >= 3.
        qpos: (N, nq) positions.

    Returns:
        ``qvel`` (N, nv) and ``qacc`` (N, nv).
    """
    import mujoco

    from ezr.robots.centroidal import central_differences

    n = t.shape[0]
    h = np.diff(t)
    vmid = np.zeros((n - 1, model.nv))  # velocity over each interval
    for k in range(n - 1):
        mujoco.mj_differentiatePos(model, vmid[k], h[k], qpos[k], qpos[k + 1])
    return central_differences(vmid, h)


def multibody_zmp(
    model: mujoco.MjModel,
    t: ArrayLike,
    q: ArrayLike,
    base_pos: ArrayLike,
    base_quat: ArrayLike,
    foot_left: ArrayLike,
    foot_right: ArrayLike,
    support: ArrayLike,
) -> MultibodyZmp:
    """The whole robot's ZMP for a planned motion, from MuJoCo inverse dynamics.

    Args:
        model: the MARI-3 model (scene or bare robot; contacts are disabled here).
        t: (N,) strictly increasing sample times [s], N >= 3.
        q: (N, 13) joint angles in model joint order [rad].
        base_pos: (N, 3) pelvis position, world frame [m].
        base_quat: (N, 4) pelvis orientation (w, x, y, z), world frame.
        foot_left: (N, 3) left sole center, world frame [m].
        foot_right: (N, 3) right sole center, world frame [m].
        support: (N,) support phase of each sample: ``"left"``, ``"right"`` or
            ``"double"`` (any other label counts as double support).

    Returns:
        The ZMP, the floor force and moment and the centroidal angular momentum rate.

    Raises:
        SimulationError: inputs of wrong shapes, non-increasing times, or a sample where
            the floor would have to pull (:class:`NoZmpError`, f_z <= 0, no ZMP).
    """
    t = np.asarray(t, dtype=float)
    arrays, labels = _checked_inputs(model, t, q, base_pos, base_quat, foot_left, foot_right,
                                     support)  # fmt: skip
    quat = arrays["base_quat"] / np.linalg.norm(arrays["base_quat"], axis=1, keepdims=True)
    qpos = np.hstack([arrays["base_pos"], quat, arrays["q"]])
    force, moment_o, origin, com = _floor_wrench(model, t, qpos)
    fz = force[:, 2]
    bad = np.flatnonzero(fz <= _MIN_FZ_N)
    if bad.size:
        k = int(bad[0])
        raise NoZmpError(
            f"no ZMP at t={t[k]:.4f} s: the floor would have to pull (f_z={fz[k]:.3g} N, "
            f"expected > 0); the motion is not realizable on the floor"
        )
    zmp = np.empty((t.shape[0], 2))
    zmp[:, 0] = origin[:, 0] - (moment_o[:, 1] + origin[:, 2] * force[:, 0]) / fz
    zmp[:, 1] = origin[:, 1] + (moment_o[:, 0] - origin[:, 2] * force[:, 1]) / fz
    moment = moment_o + np.cross(origin, force)
    angmom_rate = moment_o + np.cross(origin - com, force)

    ref = 0.5 * (arrays["foot_left"] + arrays["foot_right"])
    ref[labels == "left"] = arrays["foot_left"][labels == "left"]
    ref[labels == "right"] = arrays["foot_right"][labels == "right"]
    return MultibodyZmp(
        t=t,
        zmp=zmp,
        force=force,
        moment=moment,
        angmom_rate=angmom_rate,
        com=com,
        support=labels,
        zmp_support=zmp - ref[:, :2],
    )


def _checked_inputs(
    model: mujoco.MjModel,
    t: _FloatArray,
    q: ArrayLike,
    base_pos: ArrayLike,
    base_quat: ArrayLike,
    foot_left: ArrayLike,
    foot_right: ArrayLike,
    support: ArrayLike,
) -> tuple[dict[str, _FloatArray], NDArray[np.str_]]:
    """:func:`multibody_zmp`'s arrays by name and its support labels, shapes checked.

    Raises:
        SimulationError: a wrong shape, or times not strictly increasing.
    """
    if t.ndim != 1 or t.shape[0] < 3:
        raise SimulationError(f"t has shape {t.shape}: expected (N,) with N >= 3")
    n = t.shape[0]
    if not np.all(np.diff(t) > 0.0):
        raise SimulationError("t must be strictly increasing")
    arrays = {}
    for name, value, width in (
        ("q", q, model.nq - 7),
        ("base_pos", base_pos, 3),
        ("base_quat", base_quat, 4),
        ("foot_left", foot_left, 3),
        ("foot_right", foot_right, 3),
    ):
        a = np.asarray(value, dtype=float)
        if a.shape != (n, width):
            raise SimulationError(f"{name} has shape {a.shape}: expected ({n}, {width})")
        arrays[name] = a
    labels = np.asarray(support).astype(str)
    if labels.shape != (n,):
        raise SimulationError(f"support has shape {labels.shape}: expected ({n},)")
    return arrays, labels


def _floor_wrench(
    model: mujoco.MjModel, t: _FloatArray, qpos: _FloatArray
) -> tuple[_FloatArray, _FloatArray, _FloatArray, _FloatArray]:
    """MuJoCo's inverse dynamics of the free-floating motion, sample by sample.

    Returns:
        (N, 3) each: the force on the pelvis (the floor's, world axes) [N], its moment
        about the pelvis origin (world axes) [N·m], that origin and the CoM [m].
    """
    import mujoco

    n = t.shape[0]
    qvel, qacc = motion_derivatives(model, t, qpos)
    inv_model = _inverse_model(model)
    data = mujoco.MjData(inv_model)
    root = np.empty((n, 6))  # the generalized force on the free joint
    com = np.empty((n, 3))
    rot = np.empty((n, 9))
    # The data's arrays and the functions looked up once, the rotations applied after
    # the loop (the same products): a tenth of a second of Python on a 20-step plan.
    pos, vel, acc = data.qpos, data.qvel, data.qacc
    frc, subtree_com = data.qfrc_inverse, data.subtree_com
    inverse, quat2mat = mujoco.mj_inverse, mujoco.mju_quat2Mat
    for k in range(n):
        pos[:], vel[:], acc[:] = qpos[k], qvel[k], qacc[k]
        inverse(inv_model, data)
        quat2mat(rot[k], qpos[k, 3:7])
        root[k] = frc[:6]
        com[k] = subtree_com[0]
    moment_o = (rot.reshape(n, 3, 3) @ root[:, 3:6, None])[..., 0]
    return root[:, :3].copy(), moment_o, qpos[:, :3].copy(), com


def _inverse_model(model: mujoco.MjModel) -> mujoco.MjModel:
    """A copy of ``model`` with contacts and constraints disabled (free floating)."""
    import copy

    import mujoco

    inv = copy.copy(model)  # MjModel.__copy__ is a full mj_copyModel
    inv.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)
    inv.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
    return inv
