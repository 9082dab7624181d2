"""The compiled pass of :mod:`ezr.robots.centroidal`: a forward recursion over the tree.

Per sample, each body's pose, angular velocity and acceleration and CoM acceleration
from the motion's ``qpos``, ``qvel`` and ``qacc``; then the whole-body CoM, the floor
force and the centroidal angular momentum's rate (world axes).
"""

from __future__ import annotations

import numba
import numpy as np
from numpy.typing import NDArray

__all__ = ["centroidal"]

_FloatArray = NDArray[np.float64]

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
def centroidal(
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
            origin = _add(_row(xpos[p]), _mv(xmat[p], _row(body_pos[b])))
            j = body_jnt[b]
            if j >= 0:
                _hinge_motion(
                    b, p, origin, rot, jnt_pos[b], jnt_axis[b], qpos[k, 7 + j], qvel[k, 6 + j],
                    qacc[k, 6 + j], xpos, xmat, omega, alpha, acc,
                )  # fmt: skip
            else:
                xp, wp, ap = _row(xpos[p]), _row(omega[p]), _row(alpha[p])
                _put(xpos[b], origin)
                for i in range(3):  # a loop: a slice assignment compiles an error message
                    for c in range(3):
                        xmat[b, i, c] = rot[i, c]
                _put(omega[b], wp)
                _put(alpha[b], ap)
                _put(acc[b], _rigid(_row(acc[p]), ap, wp, _sub(origin, xp)))
        com, lin = _com_and_force(mass, ipos, total, xpos, xmat, omega, alpha, acc, cpos, cacc)
        ldot = _momentum_rate(mass, inertia, com, xmat, omega, alpha, cpos, cacc, rot, iw)
        _put(com_out[k], com)
        _put(acc_out[k], _scale(lin, 1.0 / total))
        _put(force_out[k], (lin[0], lin[1], lin[2] + total * gravity))
        _put(ldot_out[k], ldot)
    return com_out, acc_out, force_out, ldot_out


@numba.njit(cache=True)
def _hinge_motion(
    b: int,
    p: int,
    origin: _V3,
    rot: _FloatArray,
    jnt_pos: _FloatArray,
    jnt_axis: _FloatArray,
    angle: float,
    rate: float,
    accel: float,
    xpos: _FloatArray,
    xmat: _FloatArray,
    omega: _FloatArray,
    alpha: _FloatArray,
    acc: _FloatArray,
) -> None:
    """Body ``b``'s pose, angular velocity and acceleration and origin's acceleration.

    Its hinge turns it by ``angle`` [rad] at ``rate`` [rad/s], ``accel`` [rad/s²] from
    its parent ``p``; ``origin`` and ``rot`` are its pose before the hinge turns.
    """
    xp = _row(xpos[p])
    wp = _row(omega[p])
    ap = _row(alpha[p])
    anchor = _add(origin, _mv(rot, _row(jnt_pos)))
    w = _mv(rot, _row(jnt_axis))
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
    wb = _add(wp, _scale(w, rate))
    ab = _add(_add(ap, _scale(w, accel)), _scale(_cross(wp, w), rate))
    _put(omega[b], wb)
    _put(alpha[b], ab)
    _put(acc[b], _rigid(a_anchor, ab, wb, d))


@numba.njit(cache=True)
def _com_and_force(
    mass: _FloatArray,
    ipos: _FloatArray,
    total: float,
    xpos: _FloatArray,
    xmat: _FloatArray,
    omega: _FloatArray,
    alpha: _FloatArray,
    acc: _FloatArray,
    cpos: _FloatArray,
    cacc: _FloatArray,
) -> tuple[_V3, _V3]:
    """The whole-body CoM [m] and ``Σ m a`` [N]; each body's CoM and its acceleration."""
    com = (0.0, 0.0, 0.0)
    lin = (0.0, 0.0, 0.0)
    for b in range(1, mass.shape[0]):
        d = _mv(xmat[b], _row(ipos[b]))
        cb = _add(_row(xpos[b]), d)
        a = _rigid(_row(acc[b]), _row(alpha[b]), _row(omega[b]), d)
        _put(cpos[b], cb)
        _put(cacc[b], a)
        com = _add(com, _scale(cb, mass[b]))
        lin = _add(lin, _scale(a, mass[b]))
    return _scale(com, 1.0 / total), lin


@numba.njit(cache=True)
def _momentum_rate(
    mass: _FloatArray,
    inertia: _FloatArray,
    com: _V3,
    xmat: _FloatArray,
    omega: _FloatArray,
    alpha: _FloatArray,
    cpos: _FloatArray,
    cacc: _FloatArray,
    rot: _FloatArray,
    iw: _FloatArray,
) -> _V3:
    """The centroidal angular momentum's rate L̇ about ``com`` [N·m]."""
    ldot = (0.0, 0.0, 0.0)
    for b in range(1, mass.shape[0]):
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
    return ldot
