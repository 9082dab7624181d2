"""The compiled core of the CoM-based IK: residual, Jacobian and Newton-Raphson series.

Used by :class:`ezr.robots.ik.CoMIK`; the kinematics come from :mod:`ezr.robots.tree`.
"""

from __future__ import annotations

import numba
import numpy as np
from numpy.typing import NDArray

from ezr.robots.small_linalg import copy_into, inverse_into, max_abs
from ezr.robots.tree import KinematicTree, _kinematics_into, _workspace

_FloatArray = NDArray[np.float64]

#: Indices into the 13 model joints (see :data:`ezr.robots.model.JOINT_NAMES`).
_R_HIP_YAW, _R_HIP_ROLL, _R_HIP_PITCH, _R_KNEE, _R_ANKLE_PITCH, _R_ANKLE_ROLL = range(6)
_L_HIP_YAW, _L_HIP_ROLL, _L_HIP_PITCH, _L_KNEE, _L_ANKLE_PITCH, _L_ANKLE_ROLL = range(6, 12)
_WAIST_YAW = 12
#: The six free joints ``Q`` of the heuristic (17), as indices into the 13.
_FREE = (_R_HIP_ROLL, _R_HIP_PITCH, _R_ANKLE_PITCH, _L_HIP_ROLL, _L_HIP_PITCH, _L_ANKLE_PITCH)

#: The online solve's settings and scratch (:func:`_solve_sample`), one record: ``tol``
#: the residual tolerance [m]; ``max_iter`` the most Newton-Raphson iterations;
#: ``max_step`` the largest step of any joint [rad]; ``min_knee`` the least knee bend
#: [rad]; ``predict`` false (nothing to extrapolate from; a tick's time is bounded, so the
#: planning solves' damped fallback is not run); ``hmap`` (13, 6) the heuristic map from ``Q`` to
#: the 13 joints; ``target`` (1, 10) the target (``P = [P_CR, P_LR]`` [m], the two hip yaws
#: and the two soles' pitches [rad], :func:`_solve_series`). The online solve hands
#: :func:`_solve_series` ``hmap`` and ``target`` viewed as plain arrays and the scalars as
#: typed fields, so that it runs the planning solve's compiled code rather than a second
#: specialization (fixed-shape fields and literal constants are other types to numba).
SAMPLE_DTYPE = np.dtype(
    [("tol", np.float64), ("max_iter", np.int64), ("max_step", np.float64),
     ("min_knee", np.float64), ("predict", np.bool_),
     ("hmap", np.float64, (13, 6)), ("target", np.float64, (1, 10))],
    align=True,
)  # fmt: skip


def sample_settings(
    tol: float,
    max_iter: int,
    max_step: float,
    min_knee: float,
    hmap: _FloatArray,
) -> NDArray[np.void]:
    """(1,) the online solve's settings, a record of :data:`SAMPLE_DTYPE` (its fields)."""
    group = np.zeros(1, SAMPLE_DTYPE)
    for name, value in (("tol", tol), ("max_iter", max_iter), ("max_step", max_step),
                        ("min_knee", min_knee), ("hmap", hmap)):  # fmt: skip
        group[name] = value
    return group


_STATUS_OK = 0
_STATUS_NO_CONVERGENCE = 1
_STATUS_KNEE_STRAIGHT = 2
_STATUS_ILL_CONDITIONED = 3
_STATUS_TEXT = {
    _STATUS_NO_CONVERGENCE: "Newton-Raphson did not converge",
    _STATUS_KNEE_STRAIGHT: "a knee is (nearly) straight or hyper-extended",
    _STATUS_ILL_CONDITIONED: "the Jacobian is ill-conditioned (singular configuration)",
}


@numba.njit(cache=True)
def _expand_into(q6: _FloatArray, target: _FloatArray, q13: _FloatArray) -> None:
    """The 13 joint angles of the heuristic (17) from ``Q`` into ``q13``.

    The hip yaws and the soles' pitches come from ``target`` (10,) (entries 6-9): hip pitch
    + knee + ankle pitch is the sole's pitch (0: the sole parallel to the pelvis).
    """
    for base, k, yaw, pitch in ((0, 0, target[6], target[8]), (6, 3, target[7], target[9])):
        q13[base] = yaw
        q13[base + 1] = q6[k]
        q13[base + 5] = -q6[k]
        q13[base + 2] = q6[k + 1]
        q13[base + 4] = q6[k + 2]
        q13[base + 3] = pitch - (q6[k + 1] + q6[k + 2])
    q13[12] = 0.0


@numba.njit(cache=True)
def _expand_rows(q6: _FloatArray, targets: _FloatArray) -> _FloatArray:
    """(N, 13) joint angles of (N, 6) rows of ``Q``, yaws and pitches from ``targets`` (N, 10)."""
    q = np.empty((q6.shape[0], 13))
    for i in range(q6.shape[0]):
        _expand_into(q6[i], targets[i], q[i])
    return q


@numba.njit(cache=True, inline="always")
def _knees_straight(q6: _FloatArray, target: _FloatArray, min_knee: float) -> bool:
    """Whether a knee of ``Q`` with ``target``'s sole pitches bends less than ``min_knee``."""
    return (target[8] - (q6[1] + q6[2]) < min_knee) or (target[9] - (q6[4] + q6[5]) < min_knee)


@numba.njit(cache=True, inline="always")
def _unbend(q6: _FloatArray, target: _FloatArray) -> None:
    """A hyperextended knee of ``Q`` folded back to its bent mirror, in place.

    Knee ``= pitch - (hip pitch + ankle pitch)``; a negative one is made positive by
    moving the hip and ankle pitch by it each. The leg's length is even in the knee, so
    the iterate keeps its distance from the target's reach while staying on the side of
    the straight knee that a leg can take.
    """
    for k, pitch in ((1, target[8]), (4, target[9])):
        knee = pitch - (q6[k] + q6[k + 1])
        if knee < 0.0:
            q6[k] += knee
            q6[k + 1] += knee


@numba.njit(cache=True)
def _residual_jacobian_into(
    ws: tuple[_FloatArray, ...],
    out: tuple[_FloatArray, _FloatArray, _FloatArray, _FloatArray, _FloatArray],
    q6: _FloatArray,
    target: _FloatArray,
    hmap: _FloatArray,
    tree: KinematicTree,
) -> None:
    """Residual ``P(Q) - target`` (6,), Jacobian dP/dQ (6, 6), right sole in pelvis frame.

    ``target`` (10,) is ``P`` (6,), the right and left hip yaws, then the right and left
    soles' pitches [rad] (joints it sets).
    Writes into ``out = (q13, res, jac, right_sole, jac_sole)``, ``jac_sole`` (3, 6) being
    the Jacobian of the right sole (pelvis frame) with respect to Q.
    """
    q13, res, jac, sole, jac_sole = out
    _expand_into(q6, target, q13)
    _kinematics_into(
        ws, q13, tree.parent, tree.body_pos, tree.body_rot, tree.body_jnt, tree.jnt_axis,
        tree.jnt_pos, tree.mass, tree.ipos, tree.site_body, tree.site_pos, True,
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
    tree: KinematicTree,
) -> tuple[_FloatArray, _FloatArray, _FloatArray, _FloatArray]:
    """:func:`_residual_jacobian_into` with fresh arrays: ``res, jac, sole, jac_sole``."""
    out = _outputs()
    _residual_jacobian_into(
        _workspace(tree.parent.shape[0]), out, q6, target, hmap, tree,
    )  # fmt: skip
    return out[1], out[2], out[3], out[4]


@numba.njit(cache=True)
def _solve_series(
    targets: _FloatArray,
    q6_start: _FloatArray,
    guesses: _FloatArray,
    prior: _FloatArray,
    tol: float,
    max_iter: int,
    max_step: float,
    min_knee: float,
    predict: bool,
    hmap: _FloatArray,
    tree: KinematicTree,
) -> tuple[_FloatArray, NDArray[np.int64], _FloatArray, int, int, float, _FloatArray]:
    """Warm-started Newton-Raphson over a series of targets (N, 10): ``P``, hip yaws, pitches.

    ``P`` is in the pelvis's axes (the world's when the pelvis faces +x).

    Each sample starts from ``guesses[s]`` when ``guesses`` has a row per sample (e.g. the
    solution of a nearby motion), otherwise from the previous solutions (linearly
    extrapolated with ``predict``), the first from ``q6_start``. ``prior`` (0 to 2 rows)
    are the solutions before the first sample, as if the series went on from them (a
    series solved a stretch at a time, :mod:`ezr.robots.ik_series`). The series stops at a
    sample that Newton-Raphson does not solve in ``max_iter`` iterations (a straight
    knee, where the Jacobian loses rank, or a target out of reach) or whose knee is
    straighter than ``min_knee``; the planning solves try the first kind again by
    Levenberg-Marquardt (:func:`ezr.robots.ik_damped.solve_series`).

    Returns ``Q (N, 6)``, ``iterations (N,)``, ``right sole in the pelvis frame (N, 3)``,
    the index of the first failed sample (-1 if none), its status code, its residual and
    the ``Q`` its solve started from.
    """
    n = targets.shape[0]
    q_out = np.zeros((n, 6))
    iters = np.zeros(n, dtype=np.int64)
    sole = np.zeros((n, 3))
    q = q6_start.copy()
    per_sample = guesses.shape[0] == n
    ws = _workspace(tree.parent.shape[0])
    out = _outputs()
    rs = out[3]
    scratch = np.empty((6, 6))
    inv = np.empty((6, 6))
    dq = np.empty(6)
    start = np.empty(6)
    before = prior.shape[0]
    for s in range(n):
        if per_sample:
            copy_into(q, guesses[s])
        elif predict and s + before >= 2:
            last = q_out[s - 1] if s >= 1 else prior[before - 1]
            second = q_out[s - 2] if s >= 2 else prior[before + s - 2]
            for i in range(6):
                q[i] = 2.0 * last[i] - second[i]
        elif s + before >= 1:
            copy_into(q, q_out[s - 1] if s >= 1 else prior[before - 1])
        copy_into(start, q)
        status, it, err = _newton(
            ws, out, q, targets[s], tol, max_iter, max_step, scratch, inv, dq, hmap, tree,
        )  # fmt: skip
        if status == _STATUS_OK:
            iters[s] = it
            copy_into(sole[s], rs)
            if _knees_straight(q, targets[s], min_knee):  # hyperextended (min_knee 0)
                status = _STATUS_KNEE_STRAIGHT
        copy_into(q_out[s], q)
        if status != _STATUS_OK:
            return q_out, iters, sole, s, status, err, start
    return q_out, iters, sole, -1, _STATUS_OK, 0.0, start


@numba.njit(cache=True, inline="always")
def _newton(
    ws: tuple[_FloatArray, ...],
    out: tuple[_FloatArray, _FloatArray, _FloatArray, _FloatArray, _FloatArray],
    q: _FloatArray,
    target: _FloatArray,
    tol: float,
    max_iter: int,
    max_step: float,
    scratch: _FloatArray,
    inv: _FloatArray,
    dq: _FloatArray,
    hmap: _FloatArray,
    tree: KinematicTree,
) -> tuple[int, int, float]:
    """Newton-Raphson from ``q`` (updated) to ``target``, steps clipped to ``max_step``.

    ``out`` is left at the last iterate (:func:`_residual_jacobian_into`); ``scratch``,
    ``inv`` (6, 6) and ``dq`` (6,) are scratch. Returns the status, the iterations and
    the residual.
    """
    res, jac = out[1], out[2]
    err = np.inf
    for it in range(max_iter + 1):
        _residual_jacobian_into(
            ws, out, q, target, hmap, tree,
        )  # fmt: skip
        err = max_abs(res)
        if err < tol:
            return _STATUS_OK, it, err
        if it == max_iter or not np.isfinite(err):
            break
        if not inverse_into(jac, scratch, inv):
            return _STATUS_ILL_CONDITIONED, it, err
        for i in range(6):
            dq[i] = 0.0
            for c in range(6):
                dq[i] += inv[i, c] * res[c]
        step = max_abs(dq)
        scale = max_step / step if step > max_step else 1.0
        for i in range(6):
            q[i] -= scale * dq[i]
        _unbend(q, target)
    return _STATUS_NO_CONVERGENCE, max_iter, err
