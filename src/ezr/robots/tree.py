"""Forward kinematics of a floating biped's kinematic tree, compiled.

:func:`kinematic_tree` turns an ``MjModel`` (body offsets and rotations, one hinge per
body, masses and CoMs, the two sole sites) into arrays; :func:`_kinematics_into` computes
from them, with the pelvis at the origin and level, the whole-body CoM, the sole sites
and their joint Jacobians. ``tests/test_ik.py`` checks them against MuJoCo's
``mj_kinematics``, ``mj_jacSubtreeCom`` and ``mj_jacSite``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, NamedTuple

import numba
import numpy as np
from numpy.typing import NDArray

from ezr.errors import KinematicsError

if TYPE_CHECKING:
    import mujoco

__all__ = ["KinematicTree", "kinematic_tree", "tree_views"]

_FloatArray = NDArray[np.float64]
_IntArray = NDArray[np.int64]


class KinematicTree(NamedTuple):
    """The arrays of :func:`kinematic_tree`, in the compiled functions' argument order.

    A kernel called on every control tick takes it as one record (:meth:`group`, which
    numba types in one step where this tuple costs a step per field) and reads it back
    as this tuple (:func:`tree_views`).

    Attributes:
        parent: (nb,) each body's parent.
        body_pos: (nb, 3) each body's position in its parent [m].
        body_rot: (nb, 3, 3) its rotation in its parent.
        body_jnt: (nb,) its hinge among the hinges (-1 for none).
        jnt_axis: (nb, 3) the hinge's axis, body frame.
        jnt_pos: (nb, 3) its anchor, body frame [m].
        mass: (nb,) body masses [kg].
        ipos: (nb, 3) body CoMs, body frame [m].
        site_body: (2,) the bodies of the sites ``right_sole``, ``left_sole``.
        site_pos: (2, 3) their positions in those bodies [m].
    """

    parent: _IntArray
    body_pos: _FloatArray
    body_rot: _FloatArray
    body_jnt: _IntArray
    jnt_axis: _FloatArray
    jnt_pos: _FloatArray
    mass: _FloatArray
    ipos: _FloatArray
    site_body: _IntArray
    site_pos: _FloatArray

    def group(self) -> NDArray[np.void]:
        """The tree as a one-element record array whose fields are these arrays.

        The record's fields have the arrays' shapes, (nb, ·): a tree of another body count
        is another type to numba (compiled, and cached, once for each).
        """
        arrays = self._asdict()
        dtype = np.dtype([(name, a.dtype, a.shape) for name, a in arrays.items()], align=True)
        group = np.zeros(1, dtype)
        for name, a in arrays.items():
            group[name][0] = a
        return group


@numba.njit(cache=True)
def tree_views(group: Any) -> KinematicTree:  # pragma: no cover - compiled
    """The tree of a :meth:`KinematicTree.group`, its fields viewed, in compiled code.

    Args:
        group: (1,) the tree's record array.
    """
    t = group[0]
    return KinematicTree(t.parent, t.body_pos, t.body_rot, t.body_jnt, t.jnt_axis, t.jnt_pos,
                         t.mass, t.ipos, t.site_body, t.site_pos)  # fmt: skip


@numba.njit(cache=True)
def _forward_into(
    q: _FloatArray,
    parent: NDArray[np.int64],
    body_pos: _FloatArray,
    body_rot: _FloatArray,
    body_jnt: NDArray[np.int64],
    jnt_axis: _FloatArray,
    jnt_pos: _FloatArray,
    mass: _FloatArray,
    ipos: _FloatArray,
    xpos: _FloatArray,
    xmat: _FloatArray,
    anchor: _FloatArray,
    axis: _FloatArray,
    rot: _FloatArray,
    rj: _FloatArray,
    sub_m: _FloatArray,
    sub_mc: _FloatArray,
) -> None:
    """Forward kinematics of the tree, pelvis at the origin and level, any number of hinges.

    Writes body positions ``xpos`` (nb, 3) and rotations ``xmat`` (nb, 3, 3), joint
    anchors and axes (nb, 3) and subtree masses ``sub_m`` (nb,) and mass-weighted CoMs
    ``sub_mc`` (nb, 3); ``rot`` and ``rj`` are (3, 3) scratch. ``q`` holds the hinges in
    model order.
    """
    nb = parent.shape[0]
    xpos[:] = 0.0
    xmat[:] = 0.0
    for i in range(3):
        xmat[0, i, i] = 1.0
        xmat[1, i, i] = 1.0
    for b in range(2, nb):
        _place_body(b, parent[b], body_pos, body_rot, xpos, xmat, rot)
        j = body_jnt[b]
        if j >= 0:
            _turn_about_joint(b, q[j], jnt_axis, jnt_pos, xpos, xmat, anchor, axis, rot, rj)
        else:
            for i in range(3):
                for c in range(3):
                    xmat[b, i, c] = rot[i, c]
    _subtree_masses(parent, mass, ipos, xpos, xmat, sub_m, sub_mc)


@numba.njit(cache=True, inline="always")
def _place_body(
    b: int,
    p: int,
    body_pos: _FloatArray,
    body_rot: _FloatArray,
    xpos: _FloatArray,
    xmat: _FloatArray,
    rot: _FloatArray,
) -> None:
    """Body ``b``'s position from its parent ``p``'s frame, and its unturned rotation.

    The position goes into ``xpos[b]``, the rotation before its joint turns into ``rot``
    (3, 3).
    """
    for i in range(3):
        acc = xpos[p, i]
        for k in range(3):
            acc += xmat[p, i, k] * body_pos[b, k]
        xpos[b, i] = acc
        for c in range(3):
            rot[i, c] = (
                xmat[p, i, 0] * body_rot[b, 0, c]
                + xmat[p, i, 1] * body_rot[b, 1, c]
                + xmat[p, i, 2] * body_rot[b, 2, c]
            )


@numba.njit(cache=True, inline="always")
def _turn_about_joint(
    b: int,
    angle: float,
    jnt_axis: _FloatArray,
    jnt_pos: _FloatArray,
    xpos: _FloatArray,
    xmat: _FloatArray,
    anchor: _FloatArray,
    axis: _FloatArray,
    rot: _FloatArray,
    rj: _FloatArray,
) -> None:
    """Turn body ``b`` (frame ``xpos[b]``, ``rot``) by its hinge's ``angle`` [rad].

    Writes the joint's world anchor and axis, then the body's position and rotation
    ``xmat[b]``; ``rj`` (3, 3) is scratch.
    """
    for i in range(3):
        a = xpos[b, i]
        w = 0.0
        for k in range(3):
            a += rot[i, k] * jnt_pos[b, k]
            w += rot[i, k] * jnt_axis[b, k]
        anchor[b, i] = a
        axis[b, i] = w
    # Rodrigues rotation about the world axis through the anchor.
    ux, uy, uz = axis[b, 0], axis[b, 1], axis[b, 2]
    c_ = np.cos(angle)
    s_ = np.sin(angle)
    v = 1.0 - c_
    rj[0, 0] = c_ + ux * ux * v
    rj[0, 1] = ux * uy * v - uz * s_
    rj[0, 2] = ux * uz * v + uy * s_
    rj[1, 0] = uy * ux * v + uz * s_
    rj[1, 1] = c_ + uy * uy * v
    rj[1, 2] = uy * uz * v - ux * s_
    rj[2, 0] = uz * ux * v - uy * s_
    rj[2, 1] = uz * uy * v + ux * s_
    rj[2, 2] = c_ + uz * uz * v
    d0 = xpos[b, 0] - anchor[b, 0]
    d1 = xpos[b, 1] - anchor[b, 1]
    d2 = xpos[b, 2] - anchor[b, 2]
    for i in range(3):
        xpos[b, i] = anchor[b, i] + rj[i, 0] * d0 + rj[i, 1] * d1 + rj[i, 2] * d2
        for c in range(3):
            xmat[b, i, c] = rj[i, 0] * rot[0, c] + rj[i, 1] * rot[1, c] + rj[i, 2] * rot[2, c]


@numba.njit(cache=True, inline="always")
def _subtree_masses(
    parent: NDArray[np.int64],
    mass: _FloatArray,
    ipos: _FloatArray,
    xpos: _FloatArray,
    xmat: _FloatArray,
    sub_m: _FloatArray,
    sub_mc: _FloatArray,
) -> None:
    """Subtree masses ``sub_m`` (nb,) and mass-weighted CoMs ``sub_mc`` (nb, 3)."""
    nb = parent.shape[0]
    sub_m[0] = 0.0
    sub_mc[0] = 0.0
    for b in range(1, nb):
        sub_m[b] = mass[b]
        for i in range(3):
            c = xpos[b, i]
            for k in range(3):
                c += xmat[b, i, k] * ipos[b, k]
            sub_mc[b, i] = mass[b] * c
    for b in range(nb - 1, 1, -1):
        p = parent[b]
        sub_m[p] += sub_m[b]
        for i in range(3):
            sub_mc[p, i] += sub_mc[b, i]


@numba.njit(cache=True)
def _kinematics_into(
    ws: tuple[_FloatArray, ...],
    q13: _FloatArray,
    parent: NDArray[np.int64],
    body_pos: _FloatArray,
    body_rot: _FloatArray,
    body_jnt: NDArray[np.int64],
    jnt_axis: _FloatArray,
    jnt_pos: _FloatArray,
    mass: _FloatArray,
    ipos: _FloatArray,
    site_body: NDArray[np.int64],
    site_pos: _FloatArray,
    want_jac: bool,
) -> None:
    """CoM, the two sole sites and their 13-joint Jacobians, pelvis at the origin, level.

    Writes into the workspace ``ws`` (:func:`_workspace`): ``com (3,)``, ``sites (2, 3)``
    (right, left), ``jac_com (3, 13)`` and ``jac_sites (2, 3, 13)`` (only with
    ``want_jac``). Body 1 is the floating pelvis. Scalar loops and a reused workspace
    throughout: the tree is small, so allocations and array temporaries would cost
    more than the arithmetic.
    """
    nb = parent.shape[0]
    xpos, xmat, anchor, axis, rot, rj, sub_m, sub_mc, com, sites, jac_com, jac_sites = ws
    _forward_into(
        q13, parent, body_pos, body_rot, body_jnt, jnt_axis, jnt_pos, mass, ipos,
        xpos, xmat, anchor, axis, rot, rj, sub_m, sub_mc,
    )  # fmt: skip
    total = sub_m[1]
    for i in range(3):
        com[i] = sub_mc[1, i] / total
    for s in range(2):
        b = site_body[s]
        for i in range(3):
            acc = xpos[b, i]
            for k in range(3):
                acc += xmat[b, i, k] * site_pos[s, k]
            sites[s, i] = acc
    if want_jac:
        jac_com[:] = 0.0
        jac_sites[:] = 0.0
        for b in range(2, nb):
            j = body_jnt[b]
            if j < 0:
                continue
            w0, w1, w2 = axis[b, 0], axis[b, 1], axis[b, 2]
            r0 = sub_mc[b, 0] / sub_m[b] - anchor[b, 0]
            r1 = sub_mc[b, 1] / sub_m[b] - anchor[b, 1]
            r2 = sub_mc[b, 2] / sub_m[b] - anchor[b, 2]
            f = sub_m[b] / total
            jac_com[0, j] = f * (w1 * r2 - w2 * r1)
            jac_com[1, j] = f * (w2 * r0 - w0 * r2)
            jac_com[2, j] = f * (w0 * r1 - w1 * r0)
        for s in range(2):
            b = site_body[s]
            while b > 1:
                j = body_jnt[b]
                if j >= 0:
                    w0, w1, w2 = axis[b, 0], axis[b, 1], axis[b, 2]
                    r0 = sites[s, 0] - anchor[b, 0]
                    r1 = sites[s, 1] - anchor[b, 1]
                    r2 = sites[s, 2] - anchor[b, 2]
                    jac_sites[s, 0, j] = w1 * r2 - w2 * r1
                    jac_sites[s, 1, j] = w2 * r0 - w0 * r2
                    jac_sites[s, 2, j] = w0 * r1 - w1 * r0
                b = parent[b]


@numba.njit(cache=True)
def _workspace(nb: int) -> tuple[_FloatArray, ...]:
    """Scratch arrays of :func:`_kinematics_into` for a tree of ``nb`` bodies."""
    return (
        np.zeros((nb, 3)),  # xpos
        np.zeros((nb, 3, 3)),  # xmat
        np.zeros((nb, 3)),  # anchor
        np.zeros((nb, 3)),  # axis
        np.zeros((3, 3)),  # rot
        np.zeros((3, 3)),  # rj
        np.zeros(nb),  # sub_m
        np.zeros((nb, 3)),  # sub_mc
        np.zeros(3),  # com
        np.zeros((2, 3)),  # sites
        np.zeros((3, 13)),  # jac_com
        np.zeros((2, 3, 13)),  # jac_sites
    )


@numba.njit(cache=True)
def _kinematics(
    q13: _FloatArray,
    parent: NDArray[np.int64],
    body_pos: _FloatArray,
    body_rot: _FloatArray,
    body_jnt: NDArray[np.int64],
    jnt_axis: _FloatArray,
    jnt_pos: _FloatArray,
    mass: _FloatArray,
    ipos: _FloatArray,
    site_body: NDArray[np.int64],
    site_pos: _FloatArray,
    want_jac: bool,
) -> tuple[_FloatArray, _FloatArray, _FloatArray, _FloatArray]:
    """:func:`_kinematics_into` with fresh arrays: ``com, sites, jac_com, jac_sites``."""
    ws = _workspace(parent.shape[0])
    _kinematics_into(
        ws, q13, parent, body_pos, body_rot, body_jnt, jnt_axis, jnt_pos, mass, ipos,
        site_body, site_pos, want_jac,
    )  # fmt: skip
    return ws[8], ws[9], ws[10], ws[11]


def kinematic_tree(model: mujoco.MjModel) -> KinematicTree:
    """The kinematic tree of a floating biped as arrays for the compiled kinematics.

    Body 1 is the floating base (free joint first); every other body has at most one
    hinge. Returns, per body: parent index, position and rotation (3, 3) in the parent,
    joint index among the hinges (-1 for none), joint axis and anchor in the body frame,
    mass and CoM offset; then the body and position of the sites ``right_sole`` and
    ``left_sole``.

    Raises:
        KinematicsError: a body carries more than one joint, or a joint is on the base.
    """
    import mujoco

    nb = model.nbody
    body_jnt = np.full(nb, -1, dtype=np.int64)
    jnt_axis = np.zeros((nb, 3))
    jnt_pos = np.zeros((nb, 3))
    for j in range(1, model.njnt):
        b = int(model.jnt_bodyid[j])
        if body_jnt[b] >= 0 or b < 2:
            raise KinematicsError(f"body {model.body(b).name!r}: expected one hinge per body")
        body_jnt[b] = j - 1
        jnt_axis[b] = model.jnt_axis[j]
        jnt_pos[b] = model.jnt_pos[j]
    body_rot = np.zeros((nb, 3, 3))
    for b in range(nb):
        mat = np.zeros(9)
        mujoco.mju_quat2Mat(mat, model.body_quat[b])
        body_rot[b] = mat.reshape(3, 3)
    site_ids = [model.site("right_sole").id, model.site("left_sole").id]
    return KinematicTree(
        model.body_parentid.astype(np.int64),
        model.body_pos.copy(),
        body_rot,
        body_jnt,
        jnt_axis,
        jnt_pos,
        model.body_mass.copy(),
        model.body_ipos.copy(),
        model.site_bodyid[site_ids].astype(np.int64),
        model.site_pos[site_ids].copy(),
    )
