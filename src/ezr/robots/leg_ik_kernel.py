"""The compiled core of the generic leg IK (:mod:`ezr.robots.leg_ik`).

The kinematic tree of :func:`ezr.robots.tree.kinematic_tree`, any number of hinges, the
pelvis level at position ``p``: the whole-body CoM, both sole sites and their frames,
and the Jacobian of the fifteen residuals (CoM, right sole position and rotation, left
sole position and rotation) with respect to ``p`` and the twelve leg joints. A sole's
rotation residual is the rotation vector of ``R_targetᵀ R_sole``; its rows of the
Jacobian, ``R_targetᵀ ω``, are exact where that rotation is the identity (at the
solution), so Newton-Raphson converges quadratically.
"""

from __future__ import annotations

import numba
import numpy as np
from numpy.typing import NDArray

from ezr.robots.tree import KinematicTree, _forward_into

_FloatArray = NDArray[np.float64]


@numba.njit(cache=True)
def _rotvec(r: _FloatArray) -> _FloatArray:
    """Rotation vector of a rotation matrix close to the identity."""
    v = np.empty(3)
    v[0] = 0.5 * (r[2, 1] - r[1, 2])
    v[1] = 0.5 * (r[0, 2] - r[2, 0])
    v[2] = 0.5 * (r[1, 0] - r[0, 1])
    s = np.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
    if s < 1e-12:
        return v
    c = 0.5 * (r[0, 0] + r[1, 1] + r[2, 2] - 1.0)
    return v * (np.arctan2(s, c) / s)


@numba.njit(cache=True)
def turn_z(v: _FloatArray, cos: float, sin: float) -> _FloatArray:
    """(3,) vector ``v`` turned about z by the angle of cosine ``cos`` and sine ``sin``."""
    out = np.empty(3)
    out[0] = cos * v[0] - sin * v[1]
    out[1] = sin * v[0] + cos * v[1]
    out[2] = v[2]
    return out


@numba.njit(cache=True)
def turned_sample(
    com: _FloatArray, foot_left: _FloatArray, foot_right: _FloatArray, yaw: _FloatArray
) -> _FloatArray:
    """One sample's targets (1, 15) (:func:`residual_jacobian`) in the pelvis heading frame.

    From world targets (3,) each [m] and ``yaw`` (3,): pelvis, left and right sole yaw
    [rad]; as :meth:`ezr.robots.leg_ik.LegIK._targets` on one sample (the online path).
    """
    cos, sin = np.cos(yaw[0]), np.sin(yaw[0])
    targets = np.zeros((1, 15))
    for start, point in ((0, com), (3, foot_right), (9, foot_left)):
        turned = turn_z(point, cos, -sin)
        for i in range(3):  # a loop: a slice assignment compiles numba's error message
            targets[0, start + i] = turned[i]
    two_pi = 2.0 * np.pi
    for col, sole_yaw in ((8, yaw[2]), (14, yaw[1])):  # rotation vectors (0, 0, yaw - ψ)
        rel = sole_yaw - yaw[0]
        targets[0, col] = rel - two_pi * np.round(rel / two_pi)
    return targets


@numba.njit(cache=True)
def _rotation_into(v0: float, v1: float, v2: float, r: _FloatArray) -> None:
    """The rotation matrix of the nonzero rotation vector ``(v0, v1, v2)`` [rad], into ``r``."""
    angle = np.sqrt(v0 * v0 + v1 * v1 + v2 * v2)
    k0, k1, k2 = v0 / angle, v1 / angle, v2 / angle
    c, s = np.cos(angle), np.sin(angle)
    v = 1.0 - c
    r[0, 0], r[0, 1], r[0, 2] = c + k0 * k0 * v, k0 * k1 * v - k2 * s, k0 * k2 * v + k1 * s
    r[1, 0], r[1, 1], r[1, 2] = k1 * k0 * v + k2 * s, c + k1 * k1 * v, k1 * k2 * v - k0 * s
    r[2, 0], r[2, 1], r[2, 2] = k2 * k0 * v - k1 * s, k2 * k1 * v + k0 * s, c + k2 * k2 * v


@numba.njit(cache=True)
def _workspace(nb: int, nj: int, legs: NDArray[np.int64]) -> tuple:
    """Scratch for :func:`_residual_jacobian_into` on a tree of ``nb`` bodies, ``nj`` hinges."""
    column = np.full(nj, -1, dtype=np.int64)  # hinge -> Jacobian column (legs only)
    for k in range(legs.shape[0]):
        column[legs[k]] = 3 + k
    return (
        np.zeros((nb, 3)), np.zeros((nb, 3, 3)), np.zeros((nb, 3)), np.zeros((nb, 3)),
        np.zeros(nb), np.zeros((nb, 3)), np.empty((3, 3)), np.empty((3, 3)), column,
        np.empty(15), np.zeros((15, 15)), np.empty((2, 3, 3)),
    )  # fmt: skip


@numba.njit(cache=True)
def residual_jacobian(
    p: _FloatArray,
    q: _FloatArray,
    target: _FloatArray,
    legs: NDArray[np.int64],
    tree: KinematicTree,
) -> tuple[_FloatArray, _FloatArray]:
    """Residual (15,) and Jacobian (15, 15) at pelvis position ``p`` and hinges ``q``.

    ``target`` (15,): CoM (3), right sole (3), right sole orientation (3), left sole (3),
    left sole orientation (3) [m, rad], each orientation a rotation vector in the
    pelvis's axes (zero: level, facing the pelvis's +x); ``legs`` (12,) the hinge indices
    of the right then the left leg; sites are (right, left).
    """
    ws = _workspace(tree[0].shape[0], q.shape[0], legs)
    _residual_jacobian_into(p, q, target, tree, ws)
    return ws[9], ws[10]


@numba.njit(cache=True)
def _residual_jacobian_into(
    p: _FloatArray,
    q: _FloatArray,
    target: _FloatArray,
    tree: KinematicTree,
    ws: tuple,
) -> None:
    """:func:`residual_jacobian` into the workspace's residual and Jacobian (``ws[9:11]``)."""
    parent, body_pos, body_rot, body_jnt, jnt_axis, jnt_pos, mass, ipos, site_body, site_pos = tree
    xpos, xmat, anchor, axis, sub_m, sub_mc, rot_a, rot_b, column, res, jac, rot = ws
    anchor[:] = 0.0
    axis[:] = 0.0
    sub_m[:] = 0.0
    sub_mc[:] = 0.0
    jac[:] = 0.0
    _forward_into(
        q, parent, body_pos, body_rot, body_jnt, jnt_axis, jnt_pos, mass, ipos,
        xpos, xmat, anchor, axis, rot_a, rot_b, sub_m, sub_mc,
    )  # fmt: skip
    _com_rows(p, target, body_jnt, column, axis, anchor, sub_m, sub_mc, res, jac)
    for side in range(2):
        _sole_rows(side, p, target, parent, body_jnt, site_body, site_pos, column, xpos, xmat,
                   anchor, axis, rot, res, jac)  # fmt: skip


@numba.njit(cache=True)
def _com_rows(
    p: _FloatArray,
    target: _FloatArray,
    body_jnt: NDArray[np.int64],
    column: NDArray[np.int64],
    axis: _FloatArray,
    anchor: _FloatArray,
    sub_m: _FloatArray,
    sub_mc: _FloatArray,
    res: _FloatArray,
    jac: _FloatArray,
) -> None:
    """The CoM's residual and Jacobian rows (0-2) from the subtree masses and CoMs."""
    nb = body_jnt.shape[0]
    total = sub_m[1]
    for i in range(3):
        res[i] = p[i] + sub_mc[1, i] / total - target[i]
        jac[i, i] = 1.0
    for b in range(2, nb):
        j = body_jnt[b]
        if j < 0 or column[j] < 0:
            continue
        w = axis[b]
        f = sub_m[b] / total
        r0 = sub_mc[b, 0] / sub_m[b] - anchor[b, 0]
        r1 = sub_mc[b, 1] / sub_m[b] - anchor[b, 1]
        r2 = sub_mc[b, 2] / sub_m[b] - anchor[b, 2]
        col = column[j]
        jac[0, col] = f * (w[1] * r2 - w[2] * r1)
        jac[1, col] = f * (w[2] * r0 - w[0] * r2)
        jac[2, col] = f * (w[0] * r1 - w[1] * r0)


@numba.njit(cache=True)
def _sole_rows(
    s: int,
    p: _FloatArray,
    target: _FloatArray,
    parent: NDArray[np.int64],
    body_jnt: NDArray[np.int64],
    site_body: NDArray[np.int64],
    site_pos: _FloatArray,
    column: NDArray[np.int64],
    xpos: _FloatArray,
    xmat: _FloatArray,
    anchor: _FloatArray,
    axis: _FloatArray,
    rot: _FloatArray,
    res: _FloatArray,
    jac: _FloatArray,
) -> None:
    """Sole site ``s``'s position and rotation residual and Jacobian rows (3 + 6 s ...).

    ``rot`` (2, 3, 3) is scratch.
    """
    row = 3 + 6 * s
    b = site_body[s]
    site = np.empty(3)
    for i in range(3):
        acc = xpos[b, i]
        for k in range(3):
            acc += xmat[b, i, k] * site_pos[s, k]
        site[i] = acc
        res[row + i] = p[i] + acc - target[row + i]
        jac[row + i, i] = 1.0
    rt, err = rot[0], rot[1]
    turned = target[row + 3] != 0.0 or target[row + 4] != 0.0 or target[row + 5] != 0.0
    if turned:  # the error R_targetᵀ R_sole
        _rotation_into(target[row + 3], target[row + 4], target[row + 5], rt)
        for i in range(3):
            for c in range(3):
                err[i, c] = (
                    rt[0, i] * xmat[b, 0, c] + rt[1, i] * xmat[b, 1, c] + rt[2, i] * xmat[b, 2, c]
                )
        rv = _rotvec(err)
    else:
        rv = _rotvec(xmat[b])
    for i in range(3):
        res[row + 3 + i] = rv[i]
    bb = b
    while bb > 1:
        j = body_jnt[bb]
        if j >= 0 and column[j] >= 0:
            w = axis[bb]
            col = column[j]
            r0, r1, r2 = (
                site[0] - anchor[bb, 0],
                site[1] - anchor[bb, 1],
                site[2] - anchor[bb, 2],
            )
            jac[row, col] = w[1] * r2 - w[2] * r1
            jac[row + 1, col] = w[2] * r0 - w[0] * r2
            jac[row + 2, col] = w[0] * r1 - w[1] * r0
            if turned:  # R_targetᵀ ω
                for i in range(3):
                    jac[row + 3 + i, col] = rt[0, i] * w[0] + rt[1, i] * w[1] + rt[2, i] * w[2]
            else:
                jac[row + 3, col] = w[0]
                jac[row + 4, col] = w[1]
                jac[row + 5, col] = w[2]
        bb = parent[bb]
