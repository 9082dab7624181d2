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

import numba
import numpy as np
from numpy.typing import ArrayLike, NDArray

from ezr.errors import SimulationError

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


# Small fixed-size algebra on tuples, which numba keeps in registers (no allocation in
# the per-sample loop).
_V3 = tuple[float, float, float]


@numba.njit(cache=True, inline="always")
def _cross(a: _V3, b: _V3) -> _V3:
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


@numba.njit(cache=True, inline="always")
def _add(a: _V3, b: _V3) -> _V3:
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


@numba.njit(cache=True, inline="always")
def _sub(a: _V3, b: _V3) -> _V3:
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


@numba.njit(cache=True, inline="always")
def _scale(a: _V3, s: float) -> _V3:
    return (a[0] * s, a[1] * s, a[2] * s)


@numba.njit(cache=True, inline="always")
def _mv(m: _FloatArray, v: _V3) -> _V3:
    return (
        m[0, 0] * v[0] + m[0, 1] * v[1] + m[0, 2] * v[2],
        m[1, 0] * v[0] + m[1, 1] * v[1] + m[1, 2] * v[2],
        m[2, 0] * v[0] + m[2, 1] * v[1] + m[2, 2] * v[2],
    )


@numba.njit(cache=True, inline="always")
def _row(a: _FloatArray) -> _V3:
    return (a[0], a[1], a[2])


@numba.njit(cache=True, inline="always")
def _put(out: _FloatArray, v: _V3) -> None:
    out[0], out[1], out[2] = v[0], v[1], v[2]


@numba.njit(cache=True, inline="always")
def _rigid(acc: _V3, alpha: _V3, omega: _V3, r: _V3) -> _V3:
    # Acceleration of a point at offset r on a body: a + α × r + ω × (ω × r).
    return _add(_add(acc, _cross(alpha, r)), _cross(omega, _cross(omega, r)))


@numba.njit(cache=True)
def _quat_to_mat(q: _FloatArray, r: _FloatArray) -> None:
    w, x, y, z = q[0], q[1], q[2], q[3]
    s = 2.0 / (w * w + x * x + y * y + z * z)
    r[0, 0] = 1.0 - s * (y * y + z * z)
    r[0, 1] = s * (x * y - w * z)
    r[0, 2] = s * (x * z + w * y)
    r[1, 0] = s * (x * y + w * z)
    r[1, 1] = 1.0 - s * (x * x + z * z)
    r[1, 2] = s * (y * z - w * x)
    r[2, 0] = s * (x * z - w * y)
    r[2, 1] = s * (y * z + w * x)
    r[2, 2] = 1.0 - s * (x * x + y * y)


@numba.njit(cache=True)
def _centroidal(
    qpos: _FloatArray,
    qvel: _FloatArray,
    qacc: _FloatArray,
    gravity: float,
    parent: NDArray[np.int64],
    body_pos: _FloatArray,
    body_rot: _FloatArray,
    body_jnt: NDArray[np.int64],
    jnt_axis: _FloatArray,
    jnt_pos: _FloatArray,
    mass: _FloatArray,
    ipos: _FloatArray,
    inertia: _FloatArray,
) -> tuple[_FloatArray, _FloatArray, _FloatArray, _FloatArray]:
    """Per sample: CoM, CoM acceleration, floor force, centroidal L̇ (all (N, 3))."""
    n = qpos.shape[0]
    nb = parent.shape[0]
    com_out = np.zeros((n, 3))
    acc_out = np.zeros((n, 3))
    force_out = np.zeros((n, 3))
    ldot_out = np.zeros((n, 3))
    xpos = np.zeros((nb, 3))
    xmat = np.zeros((nb, 3, 3))
    omega = np.zeros((nb, 3))
    alpha = np.zeros((nb, 3))
    acc = np.zeros((nb, 3))  # acceleration of the body origin
    cpos = np.zeros((nb, 3))
    cacc = np.zeros((nb, 3))
    rot = np.zeros((3, 3))
    iw = np.zeros((3, 3))
    total = 0.0
    for b in range(1, nb):
        total += mass[b]
    for k in range(n):
        # Floating base (body 1): free joint, angular rates in the base frame.
        _put(xpos[1], _row(qpos[k, 0:3]))
        _quat_to_mat(qpos[k, 3:7], xmat[1])
        _put(omega[1], _mv(xmat[1], _row(qvel[k, 3:6])))
        _put(alpha[1], _mv(xmat[1], _row(qacc[k, 3:6])))
        _put(acc[1], _row(qacc[k, 0:3]))
        for b in range(2, nb):
            p = parent[b]
            for i in range(3):
                for c in range(3):
                    rot[i, c] = (
                        xmat[p, i, 0] * body_rot[b, 0, c]
                        + xmat[p, i, 1] * body_rot[b, 1, c]
                        + xmat[p, i, 2] * body_rot[b, 2, c]
                    )
            xp = _row(xpos[p])
            wp = _row(omega[p])
            ap = _row(alpha[p])
            origin = _add(xp, _mv(xmat[p], _row(body_pos[b])))
            j = body_jnt[b]
            if j >= 0:
                anchor = _add(origin, _mv(rot, _row(jnt_pos[b])))
                w = _mv(rot, _row(jnt_axis[b]))
                angle = qpos[k, 7 + j]
                cs, sn = np.cos(angle), np.sin(angle)
                v = 1.0 - cs
                # Rodrigues rotation about the world axis w through the anchor.
                r00, r01, r02 = (
                    cs + w[0] * w[0] * v,
                    w[0] * w[1] * v - w[2] * sn,
                    w[0] * w[2] * v + w[1] * sn,
                )
                r10, r11, r12 = (
                    w[1] * w[0] * v + w[2] * sn,
                    cs + w[1] * w[1] * v,
                    w[1] * w[2] * v - w[0] * sn,
                )
                r20, r21, r22 = (
                    w[2] * w[0] * v - w[1] * sn,
                    w[2] * w[1] * v + w[0] * sn,
                    cs + w[2] * w[2] * v,
                )
                d0 = _sub(origin, anchor)
                d = (r00 * d0[0] + r01 * d0[1] + r02 * d0[2],
                     r10 * d0[0] + r11 * d0[1] + r12 * d0[2],
                     r20 * d0[0] + r21 * d0[1] + r22 * d0[2])  # fmt: skip
                _put(xpos[b], _add(anchor, d))
                for c in range(3):
                    a0, a1, a2 = rot[0, c], rot[1, c], rot[2, c]
                    xmat[b, 0, c] = r00 * a0 + r01 * a1 + r02 * a2
                    xmat[b, 1, c] = r10 * a0 + r11 * a1 + r12 * a2
                    xmat[b, 2, c] = r20 * a0 + r21 * a1 + r22 * a2
                a_anchor = _rigid(_row(acc[p]), ap, wp, _sub(anchor, xp))
                dq = qvel[k, 6 + j]
                wb = _add(wp, _scale(w, dq))
                ab = _add(_add(ap, _scale(w, qacc[k, 6 + j])), _scale(_cross(wp, w), dq))
                _put(omega[b], wb)
                _put(alpha[b], ab)
                _put(acc[b], _rigid(a_anchor, ab, wb, d))
            else:
                _put(xpos[b], origin)
                xmat[b] = rot
                _put(omega[b], wp)
                _put(alpha[b], ap)
                _put(acc[b], _rigid(_row(acc[p]), ap, wp, _sub(origin, xp)))
        com = (0.0, 0.0, 0.0)
        lin = (0.0, 0.0, 0.0)
        for b in range(1, nb):
            d = _mv(xmat[b], _row(ipos[b]))
            cb = _add(_row(xpos[b]), d)
            a = _rigid(_row(acc[b]), _row(alpha[b]), _row(omega[b]), d)
            _put(cpos[b], cb)
            _put(cacc[b], a)
            com = _add(com, _scale(cb, mass[b]))
            lin = _add(lin, _scale(a, mass[b]))
        com = _scale(com, 1.0 / total)
        ldot = (0.0, 0.0, 0.0)
        for b in range(1, nb):
            # World inertia R I Rᵀ of body b about its CoM.
            for i in range(3):
                for c in range(3):
                    rot[i, c] = (
                        xmat[b, i, 0] * inertia[b, 0, c]
                        + xmat[b, i, 1] * inertia[b, 1, c]
                        + xmat[b, i, 2] * inertia[b, 2, c]
                    )
            for i in range(3):
                for c in range(3):
                    iw[i, c] = (
                        rot[i, 0] * xmat[b, c, 0]
                        + rot[i, 1] * xmat[b, c, 1]
                        + rot[i, 2] * xmat[b, c, 2]
                    )
            wb = _row(omega[b])
            ldot = _add(ldot, _scale(_cross(_sub(_row(cpos[b]), com), _row(cacc[b])), mass[b]))
            ldot = _add(ldot, _add(_mv(iw, _row(alpha[b])), _cross(wb, _mv(iw, wb))))
        _put(com_out[k], com)
        _put(acc_out[k], _scale(lin, 1.0 / total))
        _put(force_out[k], (lin[0], lin[1], lin[2] + total * gravity))
        _put(ldot_out[k], ldot)
    return com_out, acc_out, force_out, ldot_out


class Centroidal:
    """Compiled centroidal dynamics of a MuJoCo biped model.

    Args:
        model: a floating-base model whose body 1 carries the free joint and every other
            body at most one hinge, with sites ``right_sole`` and ``left_sole`` (the
            packaged MARI-3 model when omitted).
    """

    def __init__(self, model: mujoco.MjModel | None = None) -> None:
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
        com, com_acc, force, ldot = _centroidal(qpos, qvel, qacc, self.gravity, *self._tree)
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
