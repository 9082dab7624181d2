"""The whole robot's centroidal dynamics along a sampled motion, compiled.

For a floating-base tree of hinges (the kinematic tree of :func:`ezr.robots.ik.kinematic_tree`)
and a motion sampled as ``qpos`` rows, this module computes at every sample what
:mod:`ezr.robots.multibody` gets from MuJoCo's inverse dynamics, but in one compiled pass:

* generalized velocities and accelerations by the same finite differences as
  :func:`ezr.robots.multibody.motion_derivatives` (central, second order on a uniform grid,
  the base rotation through the quaternion's relative rotation in the base frame);
* a forward recursion over the tree for each body's angular velocity ``ω_b``, angular
  acceleration ``α_b`` and CoM acceleration ``a_b``;
* the floor force ``f = Σ m_b a_b + M g e_z`` and the rate of the centroidal angular
  momentum ``L̇ = Σ [m_b (c_b − c) × a_b + I_b α_b + ω_b × (I_b ω_b)]`` (world axes, about
  the whole-body CoM ``c``);
* the ZMP on the floor z = 0: ``p_x = c_x − (L̇_y + c_z f_x) / f_z`` and
  ``p_y = c_y + (L̇_x − c_z f_y) / f_z``.

It is what the ``multibody`` planning iteration (:mod:`ezr.consistency`) evaluates on
every pass; ``tests/test_centroidal.py`` checks it against MuJoCo's ``mj_inverse``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ezr.errors import SimulationError
from ezr.robots.centroidal_kernel import centroidal
from ezr.robots.lumped import legs_only

if TYPE_CHECKING:
    import mujoco

__all__ = ["Centroidal", "CentroidalMotion", "central_differences", "differentiate"]

_FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class CentroidalMotion:
    """Centroidal figures of a sampled motion, world frame.

    Attributes:
        com: (N, 3) whole-body CoM [m].
        com_acc: (N, 3) its acceleration [m/s²].
        force: (N, 3) floor force the motion needs, ``M (c̈ + g e_z)`` [N].
        angmom_rate: (N, 3) rate of the angular momentum about the CoM [N·m].
        zmp: (N, 2) ZMP on the floor plane z = 0 [m]; NaN where ``f_z <= 0``.
    """

    com: _FloatArray
    com_acc: _FloatArray
    force: _FloatArray
    angmom_rate: _FloatArray
    zmp: _FloatArray


def _quat_log_rate(q0: _FloatArray, q1: _FloatArray, h: _FloatArray) -> _FloatArray:
    """Angular velocity in the frame of ``q0`` taking ``q0`` to ``q1`` in ``h``, (K, 3)."""
    w0, v0 = q0[:, :1], q0[:, 1:]
    w1, v1 = q1[:, :1], q1[:, 1:]
    # Relative rotation q0⁻¹ q1 (unit quaternions).
    w = w0 * w1 + np.sum(v0 * v1, axis=1, keepdims=True)
    v = w0 * v1 - w1 * v0 - np.cross(v0, v1)
    sign = np.where(w < 0.0, -1.0, 1.0)
    w, v = w * sign, v * sign
    s = np.linalg.norm(v, axis=1, keepdims=True)
    angle = 2.0 * np.arctan2(s, w)
    scale = np.where(s > 1e-12, angle / np.where(s > 1e-12, s, 1.0), 2.0)
    return v * scale / h[:, None]


def differentiate(t: ArrayLike, qpos: ArrayLike) -> tuple[_FloatArray, _FloatArray]:
    """Generalized velocities and accelerations of a floating-base motion.

    The same scheme as :func:`ezr.robots.multibody.motion_derivatives`, vectorized: central
    differences on the (possibly non-uniform) grid, the base's angular velocity in the
    base frame from consecutive quaternions, one-sided at the ends (the end accelerations
    repeat their neighbours).

    Args:
        t: (N,) strictly increasing times [s], N >= 3.
        qpos: (N, 7 + n) base position, base quaternion (w, x, y, z), joint angles.

    Returns:
        ``qvel`` (N, 6 + n) and ``qacc`` (N, 6 + n): base linear (world) and angular
        (base frame) rates, then joint rates.
    """
    t = np.asarray(t, dtype=float)
    qpos = np.asarray(qpos, dtype=float)
    h = np.diff(t)
    vmid = np.empty((qpos.shape[0] - 1, qpos.shape[1] - 1))
    vmid[:, :3] = np.diff(qpos[:, :3], axis=0) / h[:, None]
    vmid[:, 3:6] = _quat_log_rate(qpos[:-1, 3:7], qpos[1:, 3:7], h)
    vmid[:, 6:] = np.diff(qpos[:, 7:], axis=0) / h[:, None]
    return central_differences(vmid, h)


def central_differences(vmid: _FloatArray, h: _FloatArray) -> tuple[_FloatArray, _FloatArray]:
    """Sample velocities and accelerations from the mean velocities over the intervals.

    Args:
        vmid: (N-1, nv) velocity over each interval between samples.
        h: (N-1,) interval lengths [s].

    Returns:
        ``qvel`` (N, nv): the non-uniform central difference (one-sided at the ends), and
        ``qacc`` (N, nv): second order on a uniform grid, the ends repeating their
        neighbours.
    """
    n = vmid.shape[0] + 1
    qvel = np.empty((n, vmid.shape[1]))
    qacc = np.empty_like(qvel)
    w0 = h[1:][:, None]  # weights of the non-uniform central difference
    w1 = h[:-1][:, None]
    qvel[1:-1] = (w0 * vmid[:-1] + w1 * vmid[1:]) / (w0 + w1)
    qvel[0] = vmid[0]
    qvel[-1] = vmid[-1]
    qacc[1:-1] = (vmid[1:] - vmid[:-1]) / (0.5 * (w0 + w1))
    qacc[0] = qacc[1]
    qacc[-1] = qacc[-2]
    return qvel, qacc


class Centroidal:
    """Compiled centroidal dynamics of a MuJoCo biped model.

    Args:
        model: a floating-base model whose body 1 carries the free joint and every other
            body at most one hinge, with sites ``right_sole`` and ``left_sole`` (the
            packaged MARI-3 model when omitted).
        frozen: hinge values (nq − 7) at which the hinges off the legs stay in the
            motions to evaluate (the generic leg IK's standing posture): a motion that
            keeps them there is evaluated with those bodies lumped into the pelvis
            (:func:`ezr.robots.lumped.legs_only`), exactly and faster; any other on the
            whole tree.
    """

    def __init__(
        self, model: mujoco.MjModel | None = None, frozen: ArrayLike | None = None
    ) -> None:
        import mujoco

        from ezr.robots.ik import kinematic_tree
        from ezr.robots.model import load_model

        model = load_model(scene=False) if model is None else model
        tree = kinematic_tree(model)
        inertia = np.zeros((model.nbody, 3, 3))
        for b in range(model.nbody):
            rot = np.zeros(9)
            mujoco.mju_quat2Mat(rot, model.body_iquat[b])
            r = rot.reshape(3, 3)
            inertia[b] = r @ np.diag(model.body_inertia[b]) @ r.T
        self.nq = int(model.nq)
        self.gravity = float(-model.opt.gravity[2])
        self._tree = (*tree[:8], inertia)
        # With the hinges off the legs frozen, their bodies ride rigidly on the pelvis:
        # motions that keep them there are evaluated on the lumped tree.
        self._lumped: tuple[tuple, NDArray[np.int64], _FloatArray] | None = None
        if frozen is not None:
            q = np.asarray(frozen, dtype=float).reshape(model.nq - 7)
            reduced, reduced_inertia = legs_only(tree, q, inertia)
            moving = {int(j) for j in reduced.body_jnt if j >= 0}
            still = np.array([j for j in range(q.size) if j not in moving], dtype=np.int64)
            self._lumped = ((*reduced[:8], reduced_inertia), 7 + still, q[still])

    def evaluate(self, t: ArrayLike, qpos: ArrayLike) -> CentroidalMotion:
        """The centroidal figures of a motion sampled at times ``t``.

        Args:
            t: (N,) strictly increasing times [s], N >= 3.
            qpos: (N, nq) MuJoCo ``qpos`` rows (base position, quaternion, joints).

        Returns:
            CoM, CoM acceleration, floor force, centroidal L̇ and ZMP at every sample.

        Raises:
            SimulationError: inputs of wrong shapes or times not increasing.
        """
        t = np.asarray(t, dtype=float)
        qpos = np.ascontiguousarray(qpos, dtype=float)
        if t.ndim != 1 or t.shape[0] < 3:
            raise SimulationError(f"t has shape {t.shape}: expected (N,) with N >= 3")
        if qpos.shape != (t.shape[0], self.nq):
            raise SimulationError(
                f"qpos has shape {qpos.shape}: expected ({t.shape[0]}, {self.nq})"
            )
        if not np.all(np.diff(t) > 0.0):
            raise SimulationError("t must be strictly increasing")
        qvel, qacc = differentiate(t, qpos)
        tree = self._tree
        if self._lumped is not None and np.all(qpos[:, self._lumped[1]] == self._lumped[2]):
            tree = self._lumped[0]
        com, com_acc, force, ldot = centroidal(qpos, qvel, qacc, self.gravity, *tree)
        fz = force[:, 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            zmp = np.column_stack(
                [
                    com[:, 0] - (ldot[:, 1] + com[:, 2] * force[:, 0]) / fz,
                    com[:, 1] + (ldot[:, 0] - com[:, 2] * force[:, 1]) / fz,
                ]
            )
        zmp[fz <= 0.0] = np.nan
        return CentroidalMotion(com=com, com_acc=com_acc, force=force, angmom_rate=ldot, zmp=zmp)
