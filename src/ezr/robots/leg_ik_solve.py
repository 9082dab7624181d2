"""Newton-Raphson and its damped fallback on the generic leg IK's residuals.

The residual and Jacobian are :mod:`ezr.robots.leg_ik_kernel`'s; :func:`solve_series`
solves a series of samples (:class:`ezr.robots.leg_ik.LegIK`'s planning and online
solves), :func:`step_series` takes one step per sample (the ``multibody`` iteration's).
Where Newton's step fails (the Jacobian singular at a straight knee, or a target out of
reach) Levenberg-Marquardt (:func:`_damped`) takes over.
"""

from __future__ import annotations

import numba
import numpy as np
from numpy.typing import NDArray

from ezr.robots.leg_ik_kernel import _residual_jacobian_into, _workspace
from ezr.robots.small_linalg import copy_into, damped_step, max_abs, solve_into, sum_squares
from ezr.robots.tree import KinematicTree, tree_views

__all__ = ["solve_series", "step_series"]

_FloatArray = NDArray[np.float64]


@numba.njit(cache=True)
def _newton(
    p: _FloatArray,
    q: _FloatArray,
    target: _FloatArray,
    legs: NDArray[np.int64],
    tol: float,
    max_iter: int,
    max_step: float,
    tree: KinematicTree,
    ws: tuple,
) -> tuple[bool, int, float]:
    """Newton-Raphson in place on ``p``, ``q``: converged, iterations, residual.

    ``ws`` is :func:`_workspace`'s scratch (a series' samples share one).
    """
    res, jac = ws[9], ws[10]
    err = np.inf
    for it in range(max_iter + 1):
        _residual_jacobian_into(p, q, target, tree, ws)
        err = max_abs(res)
        if err < tol:
            return True, it, err
        if it == max_iter or not np.isfinite(err):
            break
        if not _apply_step(p, q, res, jac, legs, max_step):  # its residual and Jacobian, once
            break
    return False, max_iter, err


@numba.njit(cache=True)
def _apply_step(
    p: _FloatArray,
    q: _FloatArray,
    res: _FloatArray,
    jac: _FloatArray,
    legs: NDArray[np.int64],
    max_step: float,
) -> bool:
    """The Newton step of residual ``res`` and Jacobian ``jac``, in place on ``p``, ``q``.

    Returns False (and steps nowhere) where the Jacobian is singular.
    """
    dx = np.empty(15)
    if not solve_into(jac, res, np.empty((15, 15)), dx):
        return False
    _move(p, q, dx, legs, max_step)
    return True


@numba.njit(cache=True, inline="always")
def _move(
    p: _FloatArray, q: _FloatArray, dx: _FloatArray, legs: NDArray[np.int64], max_step: float
) -> None:
    """``p``, ``q`` moved by ``-dx`` (15,), clipped to ``max_step``, in place."""
    step = max_abs(dx)
    scale = max_step / step if step > max_step else 1.0
    for i in range(3):
        p[i] -= scale * dx[i]
    for k in range(legs.shape[0]):
        q[legs[k]] -= scale * dx[3 + k]


@numba.njit(cache=True)
def _damped(
    p: _FloatArray,
    q: _FloatArray,
    target: _FloatArray,
    legs: NDArray[np.int64],
    tol: float,
    max_iter: int,
    max_step: float,
    tree: KinematicTree,
    ws: tuple,
) -> tuple[bool, int, float]:
    """Levenberg-Marquardt in place on ``p``, ``q``: converged, iterations, residual.

    As :func:`ezr.robots.ik_kernel._damped` (the same damping schedule on the 15
    unknowns): where Newton's step fails, at a straight knee or out of reach.
    """
    res, jac = ws[9], ws[10]
    p0, q0 = p.copy(), q.copy()
    mu = 1e-3
    _residual_jacobian_into(p, q, target, tree, ws)
    cost = sum_squares(res)
    for it in range(max_iter + 1):
        err = max_abs(res)
        if err < tol:
            return True, it, err
        if it == max_iter or not np.isfinite(err):
            break
        dx, ok = damped_step(jac, res, mu)
        if not ok or max_abs(dx) < 1e-14 or mu > 1e6:
            break
        copy_into(p0, p)
        copy_into(q0, q)
        _move(p, q, dx, legs, max_step)
        _residual_jacobian_into(p, q, target, tree, ws)
        trial_cost = sum_squares(res)
        if trial_cost < cost:
            cost = trial_cost
            mu = max(mu / 3.0, 1e-12)
        else:
            copy_into(p, p0)
            copy_into(q, q0)
            _residual_jacobian_into(p, q, target, tree, ws)
            mu *= 4.0
    return False, max_iter, max_abs(res)


def solve_series(
    targets: _FloatArray,
    p_start: _FloatArray,
    q_start: _FloatArray,
    guesses_p: _FloatArray,
    guesses_q: _FloatArray,
    legs: NDArray[np.int64],
    tol: float,
    max_iter: int,
    damped_iter: int,
    max_step: float,
    tree_group: NDArray[np.void],
) -> tuple[_FloatArray, _FloatArray, NDArray[np.int64], int, float]:
    """Newton-Raphson over a series of targets.

    Each sample starts from the previous solution, or from its row of the guesses when
    they have one per sample. A sample Newton-Raphson does not solve (its Jacobian
    singular at a straight knee, or out of reach) is solved again from the same start by
    :func:`_damped` (``damped_iter`` iterations; 0: none), and the series goes on from
    its solution. The fallback is compiled apart (:func:`_damped_sample`, only when a walk
    first needs it; 2.2 s of the G1's IK on a first run after an install). ``tree_group``
    is the tree as one record (:meth:`~ezr.robots.tree.KinematicTree.group`).

    Returns pelvis positions (N, 3), hinges (N, nj), iterations (N,), the first sample
    that did not converge (-1 if none) and its residual.
    """
    part = _newton_series(targets, p_start, q_start, guesses_p, guesses_q, legs, tol,
                          max_iter, max_step, tree_group)  # fmt: skip
    if part[3] < 0 or damped_iter == 0:
        return part[:5]  # the whole series at once
    n = targets.shape[0]
    per_sample = guesses_q.shape[0] == n
    p_out, q_out = np.empty((n, 3)), np.empty((n, q_start.shape[0]))
    iters = np.zeros(n, dtype=np.int64)
    done = 0
    while True:
        p_part, q_part, it_part, fail, err, p_retry, q_retry = part
        p_out[done:], q_out[done:], iters[done:] = p_part, q_part, it_part
        if fail < 0:
            return p_out, q_out, iters, -1, 0.0
        at = done + fail
        solved, iters[at], err = _damped_sample(
            p_retry, q_retry, targets[at], legs, tol, damped_iter, max_step, tree_group,
        )  # fmt: skip
        if not solved:
            return p_out, q_out, iters, at, err
        p_out[at], q_out[at] = p_retry, q_retry
        done = at + 1
        if done == n:
            return p_out, q_out, iters, -1, 0.0
        rest = slice(done, None)
        part = _newton_series(
            targets[rest], p_retry, q_retry, guesses_p[rest] if per_sample else guesses_p,
            guesses_q[rest] if per_sample else guesses_q, legs, tol, max_iter, max_step,
            tree_group,
        )  # fmt: skip


@numba.njit(cache=True)
def _newton_series(
    targets: _FloatArray,
    p_start: _FloatArray,
    q_start: _FloatArray,
    guesses_p: _FloatArray,
    guesses_q: _FloatArray,
    legs: NDArray[np.int64],
    tol: float,
    max_iter: int,
    max_step: float,
    tree_group: NDArray[np.void],
) -> tuple[_FloatArray, _FloatArray, NDArray[np.int64], int, float, _FloatArray, _FloatArray]:
    """:func:`solve_series` without the fallback: it stops at a sample it does not solve.

    Returns :func:`solve_series`' values, then the pelvis position and hinges that sample
    started from.
    """
    tree = tree_views(tree_group)
    n = targets.shape[0]
    p_out = np.empty((n, 3))
    q_out = np.empty((n, q_start.shape[0]))
    iters = np.zeros(n, dtype=np.int64)
    p = p_start.copy()
    q = q_start.copy()
    p_retry, q_retry = p.copy(), q.copy()  # each sample's start, for the damped retry
    per_sample = guesses_q.shape[0] == n
    ws = _workspace(tree[0].shape[0], q.shape[0], legs)
    for s in range(n):
        if per_sample:
            copy_into(p, guesses_p[s])
            copy_into(q, guesses_q[s])
        copy_into(p_retry, p)
        copy_into(q_retry, q)
        done, iters[s], err = _newton(p, q, targets[s], legs, tol, max_iter, max_step, tree, ws)
        if not done:
            return p_out, q_out, iters, s, err, p_retry, q_retry
        copy_into(p_out[s], p)
        copy_into(q_out[s], q)
    return p_out, q_out, iters, -1, 0.0, p_retry, q_retry


@numba.njit(cache=True)
def _damped_sample(
    p: _FloatArray,
    q: _FloatArray,
    target: _FloatArray,
    legs: NDArray[np.int64],
    tol: float,
    max_iter: int,
    max_step: float,
    tree_group: NDArray[np.void],
) -> tuple[bool, int, float]:
    """:func:`_damped` for one sample from ``p``, ``q`` (updated): solved, iterations, residual."""
    tree = tree_views(tree_group)
    ws = _workspace(tree[0].shape[0], q.shape[0], legs)
    return _damped(p, q, target, legs, tol, max_iter, max_step, tree, ws)


@numba.njit(cache=True)
def step_series(
    targets: _FloatArray,
    guesses_p: _FloatArray,
    guesses_q: _FloatArray,
    legs: NDArray[np.int64],
    max_step: float,
    tree: KinematicTree,
) -> tuple[_FloatArray, _FloatArray, _FloatArray]:
    """One Newton step per sample from the guesses; the residuals before the steps.

    A guess whose Jacobian is singular (a straight knee) takes the damped step of
    :func:`_damped` (damping ``‖r‖²``) instead.

    Raises:
        LinAlgError: even the damped matrix is singular.
    """
    n = targets.shape[0]
    p_out = guesses_p.copy()
    q_out = guesses_q.copy()
    residual = np.empty(n)
    ws = _workspace(tree[0].shape[0], q_out.shape[1], legs)
    res, jac = ws[9], ws[10]
    for s in range(n):
        p, q = p_out[s], q_out[s]
        _residual_jacobian_into(p, q, targets[s], tree, ws)
        residual[s] = max_abs(res)
        if not _apply_step(p, q, res, jac, legs, max_step):
            dx, ok = damped_step(jac, res, sum_squares(res))
            if not ok:
                raise np.linalg.LinAlgError("the leg Jacobian is singular")
            _move(p, q, dx, legs, max_step)
    return p_out, q_out, residual
