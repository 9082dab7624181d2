"""The CoM-based IK's single passes: one sample online, one Newton step per sample, errors.

:func:`_solve_sample` is :meth:`ezr.robots.ik.CoMIK.solve_sample`'s, the stabilizer's
tick (the series solve :func:`ezr.robots.ik_kernel._solve_series`, Newton-Raphson only:
a tick's time is bounded, so the damped fallback of the planning solves is left out);
:func:`newton_series` the ``multibody`` iteration's step
(:meth:`~ezr.robots.ik.CoMIK.newton_step`); :func:`failure` the error of a sample either
does not solve.
"""

from __future__ import annotations

from typing import Any

import numba
import numpy as np
from numpy.typing import NDArray

from ezr.errors import KinematicsError
from ezr.robots.ik_kernel import (
    _FREE,
    _STATUS_ILL_CONDITIONED,
    _STATUS_KNEE_STRAIGHT,
    _STATUS_NO_CONVERGENCE,
    _STATUS_OK,
    _STATUS_TEXT,
    _expand_into,
    _knees_straight,
    _outputs,
    _residual_jacobian_into,
    _solve_series,
)
from ezr.robots.small_linalg import (
    damped_step,
    inverse_into,
    max_abs,
    norm1,
    sum_squares,
)
from ezr.robots.tree import KinematicTree, _workspace

__all__ = ["failure", "newton_series"]

_FloatArray = NDArray[np.float64]


def failure(
    limits: tuple[int, int, float], when: str, p: _FloatArray, status: int,
    err: float | None = None, damped: _FloatArray | None = None,
) -> KinematicsError:  # fmt: skip
    """The error of a sample not solved at ``when``: target ``p`` (10,), ``err`` left.

    ``limits``: the IK's Newton-Raphson and Levenberg-Marquardt iterations and least knee
    bend [rad] (:class:`ezr.robots.ik.CoMIK`'s).
    ``damped``: where the Levenberg-Marquardt fallback ran too (the planning solves), the
    ``Q`` (6,) it ended on; a target it leaves unreached is out of the legs' reach by about
    ``err``, the message naming the knees' bend there.
    """
    max_iter, damped_iter, min_knee = limits
    if status == _STATUS_NO_CONVERGENCE and damped is not None and err is not None:
        knees = (p[8] - damped[1] - damped[2], p[9] - damped[4] - damped[5])
        why = (
            f"out of the legs' reach: Newton-Raphson ({max_iter} iterations) and "
            f"Levenberg-Marquardt ({damped_iter}) leave it {err * 1e3:.3g} mm away, "
            f"the right and left knee bent {knees[0]:.3g} and {knees[1]:.3g} rad"
        )
    else:
        done = f"after {max_iter} iterations at most; "
        tried = "" if err is None else f"residual {err:.3g} m {done}"
        why = f"{_STATUS_TEXT[status]} ({tried}need knee >= {min_knee} rad)"
    return KinematicsError(
        f"IK failed at {when}: target P_CR={np.round(p[:3], 6).tolist()} m, "
        f"P_LR={np.round(p[3:6], 6).tolist()} m is unreachable or singular: {why}"
    )


@numba.njit(cache=True)
def _tree_arrays(group: Any) -> KinematicTree:  # pragma: no cover - compiled
    """The tree of a :meth:`KinematicTree.group`, its fields viewed as plain arrays.

    The kernels compiled for the planning's tree (plain arrays of any shape) then serve
    it too: the fields themselves (``tree_views``) are fixed-shape types, a second
    compilation of every kernel they reach. ``reshape`` to its own shape views a field as
    a plain array, without a copy.
    """
    t = group[0]
    return KinematicTree(_plain(t.parent), _plain(t.body_pos), _plain(t.body_rot),
                         _plain(t.body_jnt), _plain(t.jnt_axis), _plain(t.jnt_pos),
                         _plain(t.mass), _plain(t.ipos), _plain(t.site_body),
                         _plain(t.site_pos))  # fmt: skip


@numba.njit(cache=True, inline="always")
def _plain(field: Any) -> Any:  # pragma: no cover - compiled
    """A record's array field viewed as a plain C array (the same memory)."""
    return field.reshape(field.shape)


@numba.njit(cache=True)
def _solve_sample(
    com: _FloatArray,
    foot_left: _FloatArray,
    foot_right: _FloatArray,
    q_guess: _FloatArray,
    yaw: _FloatArray,
    pitch: _FloatArray,
    settings_group: NDArray[np.void],
    tree_group: NDArray[np.void],
) -> tuple[_FloatArray, _FloatArray, int, float]:
    """One sample of :func:`_solve_series` from world targets and 13 joint angles.

    ``yaw`` (3,) is the pelvis, left sole and right sole yaw (world) [rad], ``pitch`` (2,)
    the left and right soles' pitch [rad];
    ``settings_group`` (1,) the settings and scratch (:data:`SAMPLE_DTYPE`; its
    ``target`` gets ``P`` in the pelvis's axes and the hip yaws), ``tree_group`` the tree
    (:meth:`KinematicTree.group`). Returns the 13 joint angles, the pelvis position
    (world), the status code and the residual.
    """
    s = settings_group[0]
    target = s.target
    tree = _tree_arrays(tree_group)
    cos, sin = np.cos(yaw[0]), np.sin(yaw[0])
    for i in range(3):
        target[0, i] = com[i] - foot_right[i]
        target[0, 3 + i] = foot_left[i] - foot_right[i]
    for k in (0, 3):  # into the pelvis's axes, R_z(ψ)ᵀ P
        x, y = target[0, k], target[0, k + 1]
        target[0, k] = cos * x + sin * y
        target[0, k + 1] = cos * y - sin * x
    target[0, 6] = _wrap(yaw[2] - yaw[0])
    target[0, 7] = _wrap(yaw[1] - yaw[0])
    target[0, 8], target[0, 9] = pitch[1], pitch[0]
    q6 = np.empty(6)
    for i in range(6):
        q6[i] = q_guess[_FREE[i]]
    none = np.zeros((0, 6))
    q_out, _, sole, _, status, err, _ = _solve_series(
        target.reshape(target.shape), q6, none, none, s.tol, s.max_iter, s.max_step,
        s.min_knee, s.predict, s.hmap.reshape(s.hmap.shape), tree,
    )  # fmt: skip
    q13 = np.empty(13)
    _expand_into(q_out[0], target[0], q13)
    base = np.empty(3)
    x, y = sole[0, 0], sole[0, 1]
    base[0] = foot_right[0] - (cos * x - sin * y)
    base[1] = foot_right[1] - (sin * x + cos * y)
    base[2] = foot_right[2] - sole[0, 2]
    return q13, base, status, err


@numba.njit(cache=True, inline="always")
def _wrap(angle: float) -> float:
    """``angle`` [rad] wrapped to [-π, π] (as :func:`ezr.robots.ik_protocol.wrap_angle`)."""
    return angle - (2.0 * np.pi) * np.round(angle / (2.0 * np.pi))


#: :func:`_newton_series`' mark of a sample whose step is damped (:func:`_damped_steps`).
_STATUS_DAMP = 4


def newton_series(
    targets: _FloatArray,
    guesses: _FloatArray,
    max_step: float,
    min_knee: float,
    max_cond: float,
    hmap: _FloatArray,
    tree: KinematicTree,
) -> tuple[_FloatArray, _FloatArray, _FloatArray, int, int]:
    """One Newton-Raphson step per sample from ``guesses`` towards ``targets``.

    Returns ``Q (N, 6)`` after the step, the right sole in the pelvis frame after it (to
    first order) ``(N, 3)``, the residual of every guess (before its step) ``(N,)`` [m],
    and the first sample whose guess is singular (a knee bent less than ``min_knee``, or
    a Jacobian singular even damped; -1 if none) with its status code. A guess whose
    Jacobian's condition passes ``max_cond`` (a knee near straight) takes the damped step
    of :func:`ezr.robots.small_linalg.damped_step` instead of Newton's, compiled apart
    (:func:`_damped_steps`: a walk whose knees stay bent never compiles it).
    """
    q_out, sole, residual, status = _newton_series(
        targets, guesses, max_step, min_knee, max_cond, hmap, tree,
    )  # fmt: skip
    damp = np.flatnonzero(status == _STATUS_DAMP)
    if damp.size:
        _damped_steps(targets, guesses, damp, max_step, hmap, tree, q_out, sole, status)
    failed = np.flatnonzero(status != _STATUS_OK)
    if failed.size:
        return q_out, sole, residual, int(failed[0]), int(status[failed[0]])
    return q_out, sole, residual, -1, _STATUS_OK


@numba.njit(cache=True, inline="always")
def _take_step(
    q_out: _FloatArray, sole: _FloatArray, s: int, g: _FloatArray, dq: _FloatArray,
    rs: _FloatArray, jac_sole: _FloatArray, max_step: float,
) -> None:  # fmt: skip
    """Sample ``s``'s step ``dq`` from ``g``, clipped to ``max_step``, into its rows."""
    scale = 1.0
    largest = max_abs(dq)
    if largest > max_step:
        scale = max_step / largest
    for i in range(6):
        q_out[s, i] = g[i] - scale * dq[i]
    for i in range(3):
        acc = rs[i]
        for c in range(6):
            acc -= jac_sole[i, c] * scale * dq[c]  # to first order, like the step
        sole[s, i] = acc


@numba.njit(cache=True)
def _newton_series(
    targets: _FloatArray,
    guesses: _FloatArray,
    max_step: float,
    min_knee: float,
    max_cond: float,
    hmap: _FloatArray,
    tree: KinematicTree,
) -> tuple[_FloatArray, _FloatArray, _FloatArray, NDArray[np.int64]]:
    """:func:`newton_series`' Newton steps: the rows and every sample's status.

    A sample whose step is to be damped is left to :func:`_damped_steps`
    (:data:`_STATUS_DAMP`).
    """
    n = targets.shape[0]
    q_out = np.empty((n, 6))
    sole = np.empty((n, 3))
    residual = np.empty(n)
    status = np.zeros(n, dtype=np.int64)
    ws = _workspace(tree.parent.shape[0])
    out = _outputs()
    res, jac, rs, jac_sole = out[1], out[2], out[3], out[4]
    scratch = np.empty((6, 6))
    inv = np.empty((6, 6))
    dq = np.empty(6)
    for s in range(n):
        g = guesses[s]
        _residual_jacobian_into(
            ws, out, g, targets[s], hmap, tree,
        )  # fmt: skip
        residual[s] = max_abs(res)
        ok = inverse_into(jac, scratch, inv)
        if _knees_straight(g, targets[s], min_knee):
            status[s] = _STATUS_KNEE_STRAIGHT
            continue
        if not ok or norm1(jac) * norm1(inv) > max_cond:  # near a straight knee: damped
            status[s] = _STATUS_DAMP
            continue
        for i in range(6):
            dq[i] = 0.0
            for c in range(6):
                dq[i] += inv[i, c] * res[c]
        _take_step(q_out, sole, s, g, dq, rs, jac_sole, max_step)
    return q_out, sole, residual, status


@numba.njit(cache=True)
def _damped_steps(
    targets: _FloatArray,
    guesses: _FloatArray,
    rows: NDArray[np.int64],
    max_step: float,
    hmap: _FloatArray,
    tree: KinematicTree,
    q_out: _FloatArray,
    sole: _FloatArray,
    status: NDArray[np.int64],
) -> None:
    """The damped step (damping ``‖r‖²``) of each sample in ``rows``, into its rows.

    A step singular even damped is :data:`~ezr.robots.ik_kernel._STATUS_ILL_CONDITIONED`.
    """
    ws = _workspace(tree.parent.shape[0])
    out = _outputs()
    res, jac, rs, jac_sole = out[1], out[2], out[3], out[4]
    for s in rows:
        g = guesses[s]
        _residual_jacobian_into(ws, out, g, targets[s], hmap, tree)
        step, ok = damped_step(jac, res, sum_squares(res))
        if not ok:
            status[s] = _STATUS_ILL_CONDITIONED
            continue
        _take_step(q_out, sole, s, g, step, rs, jac_sole, max_step)
        status[s] = _STATUS_OK
