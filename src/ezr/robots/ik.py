"""CoM-based inverse kinematics (paper Sec. II-C, equations (17)-(19)).

The heuristic (17) fixes the orientation of both feet to that of the pelvis (straight
walking on flat ground): both hip yaws and the waist are zero, ``q_hip_roll +
q_ankle_roll = 0`` and ``q_hip_pitch + q_knee + q_ankle_pitch = 0`` in each leg. The pelvis
then stays level (identity orientation) and six joint angles remain,

    Q = [q2 q3 q5 q8 q9 q11]
      = [right hip roll, right hip pitch, right ankle pitch,
         left hip roll, left hip pitch, left ankle pitch]  [rad],

which are found by Newton-Raphson so that

    P = [P_CR, P_LR]  [m]

matches its target (18): ``P_CR`` is the true multibody CoM relative to the right sole
center and ``P_LR`` the left sole center relative to the right sole center, both in world
axes. Left support targets ``P_CL, P_RL`` are converted with (19).

Forward kinematics, the whole-body CoM and the analytic Jacobian are computed in numba
from the kinematic tree extracted from the ``MjModel`` (body offsets, joint axes, masses,
CoMs); ``tests/test_ik.py`` checks them against MuJoCo's ``mj_kinematics``,
``mj_jacSubtreeCom`` and ``mj_jacSite``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numba
import numpy as np
from numpy.typing import ArrayLike, NDArray

from ezr.errors import KinematicsError

if TYPE_CHECKING:
    import mujoco

__all__ = [
    "HEURISTIC_MAP",
    "CoMIK",
    "IKResult",
    "KinematicTree",
    "expand_heuristic",
    "kinematic_tree",
    "reduce_heuristic",
]

_FloatArray = NDArray[np.float64]
_IntArray = NDArray[np.int64]

#: The arrays of :func:`kinematic_tree`, in the compiled functions' argument order.
KinematicTree = tuple[
    _IntArray, _FloatArray, _FloatArray, _IntArray, _FloatArray, _FloatArray, _FloatArray,
    _FloatArray, _IntArray, _FloatArray,
]  # fmt: skip

#: Indices into the 13 model joints (see :data:`ezr.robots.model.JOINT_NAMES`).
_R_HIP_YAW, _R_HIP_ROLL, _R_HIP_PITCH, _R_KNEE, _R_ANKLE_PITCH, _R_ANKLE_ROLL = range(6)
_L_HIP_YAW, _L_HIP_ROLL, _L_HIP_PITCH, _L_KNEE, _L_ANKLE_PITCH, _L_ANKLE_ROLL = range(6, 12)
_WAIST_YAW = 12
#: The six free joints ``Q`` of the heuristic (17), as indices into the 13.
_FREE = (_R_HIP_ROLL, _R_HIP_PITCH, _R_ANKLE_PITCH, _L_HIP_ROLL, _L_HIP_PITCH, _L_ANKLE_PITCH)


def _heuristic_map() -> _FloatArray:
    h = np.zeros((13, 6))
    for leg, base in ((0, 0), (1, 6)):
        roll, hip, ankle = 3 * leg, 3 * leg + 1, 3 * leg + 2
        h[base + 1, roll] = 1.0  # hip roll
        h[base + 5, roll] = -1.0  # ankle roll = -hip roll
        h[base + 2, hip] = 1.0  # hip pitch
        h[base + 4, ankle] = 1.0  # ankle pitch
        h[base + 3, hip] = -1.0  # knee = -(hip pitch + ankle pitch)
        h[base + 3, ankle] = -1.0
    h.setflags(write=False)
    return h


#: (13, 6) linear map dq13/dQ of the heuristic (17): ``q13 = HEURISTIC_MAP @ Q``.
HEURISTIC_MAP: _FloatArray = _heuristic_map()

_STATUS_OK = 0
_STATUS_NO_CONVERGENCE = 1
_STATUS_KNEE_STRAIGHT = 2
_STATUS_ILL_CONDITIONED = 3
_STATUS_TEXT = {
    _STATUS_NO_CONVERGENCE: "Newton-Raphson did not converge",
    _STATUS_KNEE_STRAIGHT: "a knee is (nearly) straight or hyper-extended",
    _STATUS_ILL_CONDITIONED: "the Jacobian is ill-conditioned (singular configuration)",
}


def expand_heuristic(q6: ArrayLike) -> _FloatArray:
    """Joint angles of all 13 joints from the six free ones under the heuristic (17).

    Args:
        q6: (6,) ``Q = [q2 q3 q5 q8 q9 q11]`` [rad].

    Returns:
        (13,) joint angles in model joint order [rad]; yaws and waist are 0, each ankle
        roll is minus its hip roll (exactly) and each knee is minus the sum of its hip and
        ankle pitch.
    """
    q6 = np.asarray(q6, dtype=float)
    if q6.shape != (6,):
        raise KinematicsError(f"q6 has shape {q6.shape}: expected (6,)")
    return _expand(q6)


def reduce_heuristic(q13: ArrayLike) -> _FloatArray:
    """The six free joint angles ``Q`` of a 13-joint configuration (inverse of (17)).

    Args:
        q13: (13,) joint angles in model joint order [rad].

    Returns:
        (6,) ``Q = [q2 q3 q5 q8 q9 q11]`` [rad].
    """
    q13 = np.asarray(q13, dtype=float)
    if q13.shape != (13,):
        raise KinematicsError(f"q13 has shape {q13.shape}: expected (13,)")
    return q13[list(_FREE)].copy()


# --------------------------------------------------------------------------- numba core


@numba.njit(cache=True)
def _expand(q6: _FloatArray) -> _FloatArray:
    q = np.zeros(13)
    for base, k in ((0, 0), (6, 3)):
        q[base + 1] = q6[k]
        q[base + 5] = -q6[k]
        q[base + 2] = q6[k + 1]
        q[base + 4] = q6[k + 2]
        q[base + 3] = -(q6[k + 1] + q6[k + 2])
    return q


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
    xpos[:] = 0.0
    xmat[:] = 0.0
    for i in range(3):
        xmat[0, i, i] = 1.0
        xmat[1, i, i] = 1.0
    for b in range(2, nb):
        p = parent[b]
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
        j = body_jnt[b]
        if j >= 0:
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
            c_ = np.cos(q13[j])
            s_ = np.sin(q13[j])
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
                    xmat[b, i, c] = (
                        rj[i, 0] * rot[0, c] + rj[i, 1] * rot[1, c] + rj[i, 2] * rot[2, c]
                    )
        else:
            for i in range(3):
                for c in range(3):
                    xmat[b, i, c] = rot[i, c]
    # Body CoMs and subtree masses / CoMs.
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


@numba.njit(cache=True)
def _inverse(a: _FloatArray) -> tuple[_FloatArray, bool]:
    """Inverse of a small square matrix; returns it and whether ``a`` was invertible."""
    inv = np.empty_like(a)
    ok = _inverse_into(a, a.copy(), inv)
    return inv, ok


@numba.njit(cache=True)
def _inverse_into(a: _FloatArray, m: _FloatArray, inv: _FloatArray) -> bool:
    """Invert ``a`` into ``inv`` by Gauss-Jordan elimination with partial pivoting.

    ``m`` is scratch of ``a``'s shape. Returns whether ``a`` was invertible (a zero pivot
    makes it false). A hand-written loop: for a 6×6 matrix LAPACK's call overhead and
    the allocations are most of the cost.
    """
    n = a.shape[0]
    for r in range(n):
        for c in range(n):
            m[r, c] = a[r, c]
            inv[r, c] = 1.0 if r == c else 0.0
    for col in range(n):
        piv = col
        big = abs(m[col, col])
        for r in range(col + 1, n):
            if abs(m[r, col]) > big:
                big = abs(m[r, col])
                piv = r
        if big == 0.0 or not np.isfinite(big):
            return False
        if piv != col:
            for c in range(n):
                m[col, c], m[piv, c] = m[piv, c], m[col, c]
                inv[col, c], inv[piv, c] = inv[piv, c], inv[col, c]
        d = 1.0 / m[col, col]
        for c in range(n):
            m[col, c] *= d
            inv[col, c] *= d
        for r in range(n):
            if r != col:
                f = m[r, col]
                if f != 0.0:
                    for c in range(n):
                        m[r, c] -= f * m[col, c]
                        inv[r, c] -= f * inv[col, c]
    return True


@numba.njit(cache=True)
def _norm1(a: _FloatArray) -> float:
    best = 0.0
    for c in range(a.shape[1]):
        s = 0.0
        for r in range(a.shape[0]):
            s += abs(a[r, c])
        best = max(best, s)
    return best


@numba.njit(cache=True)
def _residual_jacobian_into(
    ws: tuple[_FloatArray, ...],
    out: tuple[_FloatArray, _FloatArray, _FloatArray, _FloatArray, _FloatArray],
    q6: _FloatArray,
    target: _FloatArray,
    hmap: _FloatArray,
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
) -> None:
    """Residual ``P(Q) - target`` (6,), Jacobian dP/dQ (6, 6), right sole in pelvis frame.

    Writes into ``out = (q13, res, jac, right_sole, jac_sole)``, ``jac_sole`` (3, 6) being
    the Jacobian of the right sole (pelvis frame) with respect to Q.
    """
    q13, res, jac, sole, jac_sole = out
    for base, k in ((0, 0), (6, 3)):
        q13[base] = 0.0
        q13[base + 1] = q6[k]
        q13[base + 5] = -q6[k]
        q13[base + 2] = q6[k + 1]
        q13[base + 4] = q6[k + 2]
        q13[base + 3] = -(q6[k + 1] + q6[k + 2])
    q13[12] = 0.0
    _kinematics_into(
        ws, q13, parent, body_pos, body_rot, body_jnt, jnt_axis, jnt_pos, mass, ipos,
        site_body, site_pos, True,
    )  # fmt: skip
    com, sites, jc, js = ws[8], ws[9], ws[10], ws[11]
    for i in range(3):
        sole[i] = sites[0, i]
        res[i] = com[i] - sites[0, i] - target[i]
        res[3 + i] = sites[1, i] - sites[0, i] - target[3 + i]
        for c in range(6):
            a = 0.0
            b = 0.0
            r = 0.0
            for k in range(13):
                h = hmap[k, c]
                if h != 0.0:
                    a += (jc[i, k] - js[0, i, k]) * h
                    b += (js[1, i, k] - js[0, i, k]) * h
                    r += js[0, i, k] * h
            jac[i, c] = a
            jac[3 + i, c] = b
            jac_sole[i, c] = r


@numba.njit(cache=True)
def _outputs() -> tuple[_FloatArray, _FloatArray, _FloatArray, _FloatArray, _FloatArray]:
    """Output arrays of :func:`_residual_jacobian_into`."""
    return np.zeros(13), np.zeros(6), np.zeros((6, 6)), np.zeros(3), np.zeros((3, 6))


@numba.njit(cache=True)
def _residual_jacobian(
    q6: _FloatArray,
    target: _FloatArray,
    hmap: _FloatArray,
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
) -> tuple[_FloatArray, _FloatArray, _FloatArray, _FloatArray]:
    """:func:`_residual_jacobian_into` with fresh arrays: ``res, jac, sole, jac_sole``."""
    out = _outputs()
    _residual_jacobian_into(
        _workspace(parent.shape[0]), out, q6, target, hmap, parent, body_pos, body_rot,
        body_jnt, jnt_axis, jnt_pos, mass, ipos, site_body, site_pos,
    )  # fmt: skip
    return out[1], out[2], out[3], out[4]


@numba.njit(cache=True)
def _solve_series(
    targets: _FloatArray,
    q6_start: _FloatArray,
    guesses: _FloatArray,
    tol: float,
    max_iter: int,
    max_step: float,
    min_knee: float,
    max_cond: float,
    predict: bool,
    hmap: _FloatArray,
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
) -> tuple[_FloatArray, NDArray[np.int64], _FloatArray, int, int, float]:
    """Warm-started Newton-Raphson over a series of targets.

    Each sample starts from ``guesses[s]`` when ``guesses`` has a row per sample (e.g. the
    solution of a nearby motion), otherwise from the previous solutions (linearly
    extrapolated with ``predict``), the first from ``q6_start``.

    Returns ``Q (N, 6)``, ``iterations (N,)``, ``right sole in the pelvis frame (N, 3)``,
    the index of the first failed sample (-1 if none), its status code and its residual.
    """
    n = targets.shape[0]
    q_out = np.zeros((n, 6))
    iters = np.zeros(n, dtype=np.int64)
    sole = np.zeros((n, 3))
    q = q6_start.copy()
    per_sample = guesses.shape[0] == n
    ws = _workspace(parent.shape[0])
    out = _outputs()
    res, jac, rs = out[1], out[2], out[3]
    scratch = np.empty((6, 6))
    inv = np.empty((6, 6))
    dq = np.empty(6)
    for s in range(n):
        if per_sample:
            q[:] = guesses[s]
        elif predict and s >= 2:
            q[:] = 2.0 * q_out[s - 1] - q_out[s - 2]
        elif s >= 1:
            q[:] = q_out[s - 1]
        status = _STATUS_NO_CONVERGENCE
        err = np.inf
        for it in range(max_iter + 1):
            _residual_jacobian_into(
                ws, out, q, targets[s], hmap, parent, body_pos, body_rot, body_jnt,
                jnt_axis, jnt_pos, mass, ipos, site_body, site_pos,
            )  # fmt: skip
            err = np.max(np.abs(res))
            if err < tol:
                status = _STATUS_OK
                iters[s] = it
                sole[s] = rs
                break
            if it == max_iter or not np.isfinite(err):
                break
            if not _inverse_into(jac, scratch, inv):
                status = _STATUS_ILL_CONDITIONED
                break
            for i in range(6):
                dq[i] = 0.0
                for c in range(6):
                    dq[i] += inv[i, c] * res[c]
            step = np.max(np.abs(dq))
            scale = max_step / step if step > max_step else 1.0
            for i in range(6):
                q[i] -= scale * dq[i]
        if status == _STATUS_OK:
            ok = _inverse_into(jac, scratch, inv)
            if -(q[1] + q[2]) < min_knee or -(q[4] + q[5]) < min_knee:
                status = _STATUS_KNEE_STRAIGHT
            elif not ok or _norm1(jac) * _norm1(inv) > max_cond:
                status = _STATUS_ILL_CONDITIONED
        if status != _STATUS_OK:
            q_out[s] = q
            return q_out, iters, sole, s, status, err
        q_out[s] = q
    return q_out, iters, sole, -1, _STATUS_OK, 0.0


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
    return (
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


@numba.njit(cache=True)
def _newton_series(
    targets: _FloatArray,
    guesses: _FloatArray,
    max_step: float,
    min_knee: float,
    max_cond: float,
    hmap: _FloatArray,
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
) -> tuple[_FloatArray, _FloatArray, _FloatArray, int, int]:
    """One Newton-Raphson step per sample from ``guesses`` towards ``targets``.

    Returns ``Q (N, 6)`` after the step, the right sole in the pelvis frame after it (to
    first order) ``(N, 3)``, the residual of every guess (before its step) ``(N,)`` [m],
    and the first sample whose guess is singular (straight knee, ill-conditioned or
    singular Jacobian; -1 if none) with its status code.
    """
    n = targets.shape[0]
    q_out = np.empty((n, 6))
    sole = np.empty((n, 3))
    residual = np.empty(n)
    status = np.zeros(n, dtype=np.int64)
    ws = _workspace(parent.shape[0])
    out = _outputs()
    res, jac, rs, jac_sole = out[1], out[2], out[3], out[4]
    scratch = np.empty((6, 6))
    inv = np.empty((6, 6))
    dq = np.empty(6)
    for s in range(n):
        g = guesses[s]
        _residual_jacobian_into(
            ws, out, g, targets[s], hmap, parent, body_pos, body_rot, body_jnt, jnt_axis,
            jnt_pos, mass, ipos, site_body, site_pos,
        )  # fmt: skip
        residual[s] = np.max(np.abs(res))
        ok = _inverse_into(jac, scratch, inv)
        if -(g[1] + g[2]) < min_knee or -(g[4] + g[5]) < min_knee:
            status[s] = _STATUS_KNEE_STRAIGHT
            continue
        if not ok or _norm1(jac) * _norm1(inv) > max_cond:
            status[s] = _STATUS_ILL_CONDITIONED
            continue
        scale = 1.0
        for i in range(6):
            dq[i] = 0.0
            for c in range(6):
                dq[i] += inv[i, c] * res[c]
        step = np.max(np.abs(dq))
        if step > max_step:
            scale = max_step / step
        for i in range(6):
            q_out[s, i] = g[i] - scale * dq[i]
        for i in range(3):
            acc = rs[i]
            for c in range(6):
                acc -= jac_sole[i, c] * scale * dq[c]  # to first order, like the step
            sole[s, i] = acc
    for s in range(n):
        if status[s] != _STATUS_OK:
            return q_out, sole, residual, s, status[s]
    return q_out, sole, residual, -1, _STATUS_OK


# --------------------------------------------------------------------------- public API


@dataclass(frozen=True)
class IKResult:
    """Joint motion of a whole walking pattern.

    Attributes:
        t: (N,) sample times [s].
        q: (N, 13) joint angles in model joint order (:data:`ezr.robots.model.JOINT_NAMES`) [rad].
        base_pos: (N, 3) pelvis (free joint ``root``) position in the world frame [m].
        base_quat: (N, 4) pelvis orientation (w, x, y, z) in the world frame; identity
            under the heuristic (17).
        iterations: (N,) Newton-Raphson iterations used per sample.
    """

    t: _FloatArray
    q: _FloatArray
    base_pos: _FloatArray
    base_quat: _FloatArray
    iterations: NDArray[np.int64]

    @property
    def qpos(self) -> _FloatArray:
        """(N, 20) MuJoCo ``qpos`` rows: base position, base quaternion, joint angles."""
        return np.hstack([self.base_pos, self.base_quat, self.q])


class CoMIK:
    """CoM-based inverse kinematics of the MARI-3 model under the heuristic (17).

    Args:
        model: the MuJoCo model (``ezr.robots.model.load_model()`` when omitted): a floating
            pelvis (body 1, free joint first) followed by the 13 hinges of
            :data:`ezr.robots.model.JOINT_NAMES`, and sites ``right_sole`` and ``left_sole``.
        tol_m: convergence threshold on the largest residual component [m].
        max_iter: Newton-Raphson iterations allowed per sample.
        max_step_rad: largest joint change of one Newton step [rad] (step clipping).
        min_knee_rad: smallest knee flexion accepted; straighter knees are singular [rad].
        max_cond: largest accepted condition number of the (6, 6) Jacobian, in the
            1-norm ``‖J‖₁ ‖J⁻¹‖₁`` (within a factor of 6 of the 2-norm one, and cheap).
    """

    def __init__(
        self,
        model: mujoco.MjModel | None = None,
        *,
        tol_m: float = 1e-9,
        max_iter: int = 50,
        max_step_rad: float = 0.3,
        min_knee_rad: float = 0.05,
        max_cond: float = 1e4,
    ) -> None:
        import mujoco

        from ezr.robots.model import JOINT_NAMES, load_model

        if model is None:
            model = load_model(scene=False)
        self.model = model
        self.tol_m = float(tol_m)
        self.max_iter = int(max_iter)
        self.max_step_rad = float(max_step_rad)
        self.min_knee_rad = float(min_knee_rad)
        self.max_cond = float(max_cond)

        names = tuple(model.joint(i).name for i in range(1, model.njnt))
        if model.jnt_type[0] != mujoco.mjtJoint.mjJNT_FREE or names != JOINT_NAMES:
            raise KinematicsError(
                f"model joints are {names}: expected a free joint followed by {JOINT_NAMES}"
            )
        self._tree = kinematic_tree(model)
        self._hmap = np.ascontiguousarray(HEURISTIC_MAP)
        key = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, "stand")
        if key >= 0:
            self.q_stand = model.key_qpos[key, 7:].copy()
        else:
            self.q_stand = expand_heuristic([0.0, -0.4, -0.4, 0.0, -0.4, -0.4])

    # ---------------------------------------------------------------- kinematics
    def fk(self, q13: ArrayLike) -> tuple[_FloatArray, _FloatArray]:
        """Forward kinematics of ``P`` with the pelvis level (any 13 joint angles).

        Args:
            q13: (13,) joint angles in model joint order [rad].

        Returns:
            ``p_cr`` (3,): whole-body CoM relative to the right sole center [m] and
            ``p_lr`` (3,): left sole center relative to the right sole center [m], both
            in world axes.
        """
        q13 = np.asarray(q13, dtype=float)
        if q13.shape != (13,):
            raise KinematicsError(f"q13 has shape {q13.shape}: expected (13,)")
        com, sites, _, _ = _kinematics(q13, *self._tree, False)
        return com - sites[0], sites[1] - sites[0]

    def com_and_soles(self, q13: ArrayLike) -> tuple[_FloatArray, _FloatArray, _FloatArray]:
        """Whole-body CoM and sole centers in the pelvis frame (pelvis at the origin, level).

        Args:
            q13: (13,) joint angles in model joint order [rad].

        Returns:
            ``com`` (3,), ``right_sole`` (3,) and ``left_sole`` (3,) [m].
        """
        q13 = np.asarray(q13, dtype=float)
        if q13.shape != (13,):
            raise KinematicsError(f"q13 has shape {q13.shape}: expected (13,)")
        com, sites, _, _ = _kinematics(q13, *self._tree, False)
        return com, sites[0], sites[1]

    def jacobian(self, q6: ArrayLike) -> _FloatArray:
        """Analytic Jacobian dP/dQ of (18) at ``Q``.

        Args:
            q6: (6,) ``Q = [q2 q3 q5 q8 q9 q11]`` [rad].

        Returns:
            (6, 6) Jacobian [m/rad]; rows ``[P_CR, P_LR]``, columns ``Q``.
        """
        q6 = np.asarray(q6, dtype=float)
        if q6.shape != (6,):
            raise KinematicsError(f"q6 has shape {q6.shape}: expected (6,)")
        _, jac, _, _ = _residual_jacobian(q6, np.zeros(6), self._hmap, *self._tree)
        return jac

    # ---------------------------------------------------------------- solving
    def _run(
        self,
        targets: _FloatArray,
        q6_start: _FloatArray,
        t: _FloatArray | None,
        predict: bool,
        guesses: _FloatArray | None = None,
    ) -> tuple[_FloatArray, NDArray[np.int64], _FloatArray]:
        guesses = np.zeros((0, 6)) if guesses is None else guesses
        q6, iters, sole, fail, status, err = _solve_series(
            targets, q6_start, guesses, self.tol_m, self.max_iter, self.max_step_rad,
            self.min_knee_rad, self.max_cond, predict, self._hmap, *self._tree,
        )  # fmt: skip
        if fail >= 0:
            when = f"t={t[fail]:.4f} s (sample {fail})" if t is not None else "the single solve"
            p = targets[fail]
            raise KinematicsError(
                f"IK failed at {when}: target P_CR={np.round(p[:3], 6).tolist()} m, "
                f"P_LR={np.round(p[3:], 6).tolist()} m is unreachable or singular: "
                f"{_STATUS_TEXT[status]} (residual {err:.3g} m after {self.max_iter} "
                f"iterations at most; need knee >= {self.min_knee_rad} rad and Jacobian "
                f"condition <= {self.max_cond:g})"
            )
        return q6, iters, sole

    def _start(self, q0: ArrayLike | None) -> _FloatArray:
        q0 = self.q_stand if q0 is None else np.asarray(q0, dtype=float)
        if q0.shape != (13,):
            raise KinematicsError(f"q0 has shape {q0.shape}: expected (13,)")
        return reduce_heuristic(q0)

    def solve(
        self, p_cr: ArrayLike, p_lr: ArrayLike, q0: ArrayLike | None = None
    ) -> tuple[_FloatArray, int]:
        """Solve (18) for the joint angles, right foot as reference.

        Args:
            p_cr: (3,) target CoM relative to the right sole center, world axes [m].
            p_lr: (3,) target left sole center relative to the right sole center [m].
            q0: (13,) initial guess in model joint order [rad]; the ``stand`` keyframe
                when omitted. Only its heuristic coordinates ``Q`` are used.

        Returns:
            ``q13`` (13,) joint angles in model joint order satisfying (17) [rad], and the
            number of Newton-Raphson iterations.

        Raises:
            KinematicsError: the target is unreachable or the solution singular.
        """
        target = np.concatenate([_vec3("p_cr", p_cr), _vec3("p_lr", p_lr)])
        q6, iters, _ = self._run(target[None, :], self._start(q0), None, False)
        return _expand(q6[0]), int(iters[0])

    def solve_left(
        self, p_cl: ArrayLike, p_rl: ArrayLike, q0: ArrayLike | None = None
    ) -> tuple[_FloatArray, int]:
        """Solve with the left foot as reference, converting the target with (19).

        Args:
            p_cl: (3,) target CoM relative to the left sole center, world axes [m].
            p_rl: (3,) target right sole center relative to the left sole center [m].
            q0: (13,) initial guess in model joint order [rad] (``stand`` when omitted).

        Returns:
            ``q13`` (13,) joint angles [rad] and the number of iterations.

        Raises:
            KinematicsError: the target is unreachable or the solution singular.
        """
        p_cl = _vec3("p_cl", p_cl)
        p_rl = _vec3("p_rl", p_rl)
        return self.solve(p_cl - p_rl, -p_rl, q0)

    def solve_pattern(
        self,
        t: ArrayLike,
        com_pos: ArrayLike,
        foot_left: ArrayLike,
        foot_right: ArrayLike,
        q0: ArrayLike | None = None,
        q_guess: ArrayLike | None = None,
    ) -> IKResult:
        """Joint motion of a whole pattern, warm-started sample to sample.

        Each sample is solved from a linear extrapolation of the two previous solutions;
        the first from ``q0`` (the ``stand`` keyframe by default). With ``q_guess``, every
        sample starts from its own row instead (the joint motion of a nearby pattern, as
        in the ``multibody`` iteration).

        Args:
            t: (N,) sample times [s].
            com_pos: (N, 3) whole-body CoM in the world frame [m].
            foot_left: (N, 3) left sole center in the world frame [m].
            foot_right: (N, 3) right sole center in the world frame [m].
            q0: (13,) initial guess for the first sample [rad].
            q_guess: (N, 13) initial guess of every sample [rad]; only its heuristic
                coordinates ``Q`` are used.

        Returns:
            The joint angles and the pelvis pose of every sample: MuJoCo's forward
            kinematics of ``IKResult.qpos`` reproduces ``com_pos``, ``foot_left`` and
            ``foot_right``.

        Raises:
            KinematicsError: a sample is unreachable or singular (the message names its
                time and target).
        """
        t = np.asarray(t, dtype=float)
        if t.ndim != 1:
            raise KinematicsError(f"t has shape {t.shape}: expected (N,)")
        n = t.shape[0]
        arrays = []
        for name, value in (("com_pos", com_pos), ("foot_left", foot_left),
                            ("foot_right", foot_right)):  # fmt: skip
            a = np.asarray(value, dtype=float)
            if a.shape != (n, 3):
                raise KinematicsError(f"{name} has shape {a.shape}: expected ({n}, 3)")
            if not np.all(np.isfinite(a)):
                raise KinematicsError(f"{name} contains non-finite values")
            arrays.append(a)
        com, left, right = arrays
        targets = np.ascontiguousarray(np.hstack([com - right, left - right]))
        guesses = None
        if q_guess is not None:
            qg = np.asarray(q_guess, dtype=float)
            if qg.shape != (n, 13):
                raise KinematicsError(f"q_guess has shape {qg.shape}: expected ({n}, 13)")
            guesses = np.ascontiguousarray(qg[:, list(_FREE)])
        q6, iters, sole = self._run(targets, self._start(q0), t, True, guesses)
        q = (self._hmap @ q6.T).T
        # Exact heuristic: ankle rolls are the negated hip rolls.
        q[:, _R_ANKLE_ROLL] = -q[:, _R_HIP_ROLL]
        q[:, _L_ANKLE_ROLL] = -q[:, _L_HIP_ROLL]
        base_quat = np.zeros((n, 4))
        base_quat[:, 0] = 1.0
        return IKResult(t=t, q=q, base_pos=right - sole, base_quat=base_quat, iterations=iters)

    def newton_step(
        self,
        t: ArrayLike,
        com_pos: ArrayLike,
        foot_left: ArrayLike,
        foot_right: ArrayLike,
        q_guess: ArrayLike,
    ) -> tuple[IKResult, _FloatArray]:
        """One Newton-Raphson step per sample from a nearby joint motion.

        For iterations in which the targets move a little from pass to pass (the
        ``multibody`` planning iteration): the error after the step is of second order in
        the guess's residual, which is returned, so a step from a guess whose residual is
        ``r`` leaves an error of about ``r² / 0.1 m``. The guesses are checked like
        :meth:`solve_pattern`'s solutions (knee flexion, Jacobian condition).

        Args:
            t: (N,) sample times [s] (for the error message).
            com_pos: (N, 3) whole-body CoM targets in the world frame [m].
            foot_left: (N, 3) left sole centers [m].
            foot_right: (N, 3) right sole centers [m].
            q_guess: (N, 13) joint motion to step from [rad].

        Returns:
            The joint motion after the step (its ``base_pos`` puts the right sole on
            ``foot_right`` to first order in the step; ``iterations`` is 1) and the residual
            (N,) of each guess against its target [m].

        Raises:
            KinematicsError: a guess is at a straight knee or singular.
        """
        t = np.asarray(t, dtype=float)
        com, left, right = (np.asarray(a, dtype=float) for a in (com_pos, foot_left, foot_right))
        qg = np.asarray(q_guess, dtype=float)
        n = t.shape[0]
        targets = np.ascontiguousarray(np.hstack([com - right, left - right]))
        q6, sole, residual, fail, status = _newton_series(
            targets, np.ascontiguousarray(qg[:, list(_FREE)]), self.max_step_rad,
            self.min_knee_rad, self.max_cond, self._hmap, *self._tree,
        )  # fmt: skip
        if fail >= 0:
            p = targets[fail]
            raise KinematicsError(
                f"IK failed at t={t[fail]:.4f} s (sample {fail}): target "
                f"P_CR={np.round(p[:3], 6).tolist()} m, P_LR={np.round(p[3:], 6).tolist()} m "
                f"is unreachable or singular: {_STATUS_TEXT[status]} (need knee >= "
                f"{self.min_knee_rad} rad and Jacobian condition <= {self.max_cond:g})"
            )
        q = (self._hmap @ q6.T).T
        q[:, _R_ANKLE_ROLL] = -q[:, _R_HIP_ROLL]
        q[:, _L_ANKLE_ROLL] = -q[:, _L_HIP_ROLL]
        base_quat = np.zeros((n, 4))
        base_quat[:, 0] = 1.0
        result = IKResult(
            t=t, q=q, base_pos=right - sole, base_quat=base_quat,
            iterations=np.ones(n, dtype=np.int64),
        )  # fmt: skip
        return result, residual


def _vec3(name: str, value: ArrayLike) -> _FloatArray:
    a = np.asarray(value, dtype=float)
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise KinematicsError(f"{name}={a.tolist()} must be a finite 3-vector [m]")
    return a
