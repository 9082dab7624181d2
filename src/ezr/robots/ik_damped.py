"""The planning IK's Levenberg-Marquardt fallback, compiled apart from its series solve.

:func:`solve_series` runs the Newton-Raphson series
(:func:`ezr.robots.ik_kernel._solve_series`) and, at a sample it does not solve, tries
Levenberg-Marquardt from the same start (:func:`_damped`), then runs the series on from
the next sample with the samples before as its prior rows: the rows one series with the
fallback inside it would give, to the bit. The fallback is compiled only when a walk
first needs it: the first plan after an install does not compile it (2.9 s of the IK's
9.2 s on this machine's two cores) when every sample solves by Newton-Raphson, as they
do on the robots' default walks.
"""

from __future__ import annotations

import numba
import numpy as np
from numpy.typing import NDArray

from ezr.robots.ik_kernel import (
    _STATUS_ILL_CONDITIONED,
    _STATUS_KNEE_STRAIGHT,
    _STATUS_NO_CONVERGENCE,
    _STATUS_OK,
    _knees_straight,
    _outputs,
    _residual_jacobian_into,
    _solve_series,
    _unbend,
)
from ezr.robots.small_linalg import copy_into, damped_step, max_abs, sum_squares
from ezr.robots.tree import KinematicTree, _workspace

__all__ = ["solve_series"]

_FloatArray = NDArray[np.float64]

#: The outcomes of Newton-Raphson that Levenberg-Marquardt tries again.
_NEWTON_FAILED = (_STATUS_NO_CONVERGENCE, _STATUS_ILL_CONDITIONED)


def solve_series(
    targets: _FloatArray,
    q6_start: _FloatArray,
    guesses: _FloatArray,
    prior: _FloatArray,
    tol: float,
    max_iter: int,
    damped_iter: int,
    max_step: float,
    min_knee: float,
    predict: bool,
    hmap: _FloatArray,
    tree: KinematicTree,
) -> tuple[_FloatArray, NDArray[np.int64], _FloatArray, int, int, float]:
    """:func:`~ezr.robots.ik_kernel._solve_series` with Levenberg-Marquardt behind it.

    A sample that Newton-Raphson does not solve is solved again from the same start by
    Levenberg-Marquardt (``damped_iter`` iterations; 0: none); out of reach, its residual
    is then the distance to the closest posture the legs reach. The arguments are the
    series solve's, with ``damped_iter``.

    Returns ``Q (N, 6)``, ``iterations (N,)``, ``right sole in the pelvis frame (N, 3)``,
    the index of the first failed sample (-1 if none), its status code and its residual
    (its ``Q`` the last iterate: Levenberg-Marquardt's where it ran).
    """
    part = _solve_series(targets, q6_start, guesses, prior, tol, max_iter, max_step,
                         min_knee, predict, hmap, tree)  # fmt: skip
    if part[3] < 0 or damped_iter == 0 or part[4] not in _NEWTON_FAILED:
        return part[:6]  # the whole series at once
    n = targets.shape[0]
    per_sample = guesses.shape[0] == n
    q6, iters, sole = np.zeros((n, 6)), np.zeros(n, dtype=np.int64), np.zeros((n, 3))
    done = 0
    while True:
        q_part, it_part, sole_part, fail, status, err, start = part
        q6[done:], iters[done:], sole[done:] = q_part, it_part, sole_part
        if fail < 0:
            return q6, iters, sole, -1, _STATUS_OK, 0.0
        at = done + fail
        if status in _NEWTON_FAILED:
            q6[at], iters[at], sole[at], status, err = _damped_sample(
                start, targets[at], tol, damped_iter, max_step, min_knee, hmap, tree,
            )  # fmt: skip
        if status != _STATUS_OK:
            return q6, iters, sole, at, status, err
        prior = np.concatenate([prior, q6[: at + 1]])[-2:]
        done = at + 1
        if done == n:
            return q6, iters, sole, -1, _STATUS_OK, 0.0
        rest = slice(done, None)
        part = _solve_series(
            targets[rest], q6_start, guesses[rest] if per_sample else guesses, prior, tol,
            max_iter, max_step, min_knee, predict, hmap, tree,
        )  # fmt: skip


@numba.njit(cache=True)
def _damped_sample(
    start: _FloatArray,
    target: _FloatArray,
    tol: float,
    max_iter: int,
    max_step: float,
    min_knee: float,
    hmap: _FloatArray,
    tree: KinematicTree,
) -> tuple[_FloatArray, int, _FloatArray, int, float]:
    """One sample by :func:`_damped` from ``start``: ``Q``, iterations, sole, status, residual.

    The sole is the right sole in the pelvis frame; a solution whose knee is straighter
    than ``min_knee`` is a failure (``_STATUS_KNEE_STRAIGHT``).
    """
    ws = _workspace(tree.parent.shape[0])
    out = _outputs()
    q = start.copy()
    status, it, err = _damped(ws, out, q, target, tol, max_iter, max_step, hmap, tree)
    if status == _STATUS_OK and _knees_straight(q, target, min_knee):
        status = _STATUS_KNEE_STRAIGHT
    return q, it, out[3].copy(), status, err


@numba.njit(cache=True)
def _damped(
    ws: tuple[_FloatArray, ...],
    out: tuple[_FloatArray, _FloatArray, _FloatArray, _FloatArray, _FloatArray],
    q: _FloatArray,
    target: _FloatArray,
    tol: float,
    max_iter: int,
    max_step: float,
    hmap: _FloatArray,
    tree: KinematicTree,
) -> tuple[int, int, float]:
    """Levenberg-Marquardt from ``q`` (updated) to ``target``, as ``ik_kernel._newton`` returns.

    Steps of ``(JᵀJ + μ I) dx = Jᵀ r`` [rad], kept when they lower ``‖r‖²``; the damping
    ``μ`` [m²] is divided by 3 after a kept step and multiplied by 4 after a refused one
    (from 1e-3). A reachable target converges as under Newton-Raphson, straight knee
    included; for one out of reach the iterates settle on the least-squares posture, the
    leg straight, and stop when their step falls below 1e-14 rad or ``μ`` passes 1e6.
    ``out`` is left at ``q``.
    """
    res, jac = out[1], out[2]
    trial = np.empty(6)
    mu = 1e-3
    _unbend(q, target)  # an extrapolated start may be hyperextended
    _residual_jacobian_into(ws, out, q, target, hmap, tree)
    cost = sum_squares(res)
    err = np.inf
    for it in range(max_iter + 1):
        err = max_abs(res)
        if err < tol:
            return _STATUS_OK, it, err
        if it == max_iter or not np.isfinite(err):
            break
        dx, ok = damped_step(jac, res, mu)
        step = max_abs(dx)
        if not ok or step < 1e-14 or mu > 1e6:
            break
        scale = max_step / step if step > max_step else 1.0
        for i in range(6):
            trial[i] = q[i] - scale * dx[i]
        _unbend(trial, target)
        _residual_jacobian_into(ws, out, trial, target, hmap, tree)
        trial_cost = sum_squares(res)
        if trial_cost < cost:
            copy_into(q, trial)
            cost = trial_cost
            mu = max(mu / 3.0, 1e-12)
        else:  # back to q: ``out`` is always at q here
            _residual_jacobian_into(ws, out, q, target, hmap, tree)
            mu *= 4.0
    return _STATUS_NO_CONVERGENCE, max_iter, err
