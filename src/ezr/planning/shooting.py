"""The single-support boundary-value problem's Newton-Raphson, compiled.

:func:`shoot` finds the initial spherical rates (θ̇0, φ̇0) whose RK4 trajectory ends at
a given CoM position: Newton-Raphson with a forward-difference Jacobian (absolute step)
and step halving, each residual one RK4 integration (:func:`ezr.planning.dynamics`'s
kernels), all in one compiled call. Two unknowns and a smooth, well-conditioned map:
MINPACK's hybrid method adds nothing here, and its relative steps degenerate for a
start from rest.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from ezr.planning.dynamics import _jit, _rk4_end

__all__ = ["CONVERGED", "NOT_CONVERGED", "SINGULAR", "shoot"]

#: :func:`shoot`'s outcomes.
CONVERGED, SINGULAR, NOT_CONVERGED = 0, 1, 2
#: The Jacobian's condition number past which the shooting is singular.
_MAX_CONDITION = 1e12
#: Step halvings per Newton step before the step is taken anyway.
_HALVINGS = 20


@_jit
def _residual(
    th0: float, ph0: float, r0: float, r1: float, end: NDArray[np.float64],
    p: NDArray[np.float64], u: NDArray[np.float64], dt: float, n: int,
) -> tuple[float, float]:  # fmt: skip
    state = np.empty(4)
    state[0], state[1], state[2], state[3] = th0, ph0, r0, r1
    x, y = _rk4_end(state, p, u, dt, n)
    return x - end[0], y - end[1]


@_jit
def _condition(a: float, b: float, c: float, d: float) -> float:
    """2-norm condition number of [[a, b], [c, d]] (its singular values' ratio)."""
    s = a * a + b * b + c * c + d * d
    det = abs(a * d - b * c)
    root = math.sqrt(max(s * s - 4.0 * det * det, 0.0))
    high, low = math.sqrt(0.5 * (s + root)), math.sqrt(max(0.5 * (s - root), 0.0))
    return math.inf if low == 0.0 else high / low


@_jit
def shoot(
    th0: float, ph0: float, guess: NDArray[np.float64], end: NDArray[np.float64],
    p: NDArray[np.float64], u: NDArray[np.float64], dt: float, n: int, tol: float,
    max_iter: int, fd_step: float,
) -> tuple[float, float, float, int, int]:  # fmt: skip
    """Initial rates (θ̇0, φ̇0) from (θ0, φ0) whose trajectory ends at ``end``.

    Returns:
        The rates, the end-position residual's largest component [m], the residual
        evaluations (RK4 integrations) and the outcome (:data:`CONVERGED`,
        :data:`SINGULAR`, :data:`NOT_CONVERGED`).
    """
    r0, r1 = guess[0], guess[1]
    e0, e1 = _residual(th0, ph0, r0, r1, end, p, u, dt, n)
    evaluations = 1
    for _ in range(max_iter):
        if max(abs(e0), abs(e1)) <= tol:
            break
        a0, a1 = _residual(th0, ph0, r0 + fd_step, r1, end, p, u, dt, n)
        b0, b1 = _residual(th0, ph0, r0, r1 + fd_step, end, p, u, dt, n)
        evaluations += 2
        j00, j10 = (a0 - e0) / fd_step, (a1 - e1) / fd_step
        j01, j11 = (b0 - e0) / fd_step, (b1 - e1) / fd_step
        finite = math.isfinite(j00 + j01 + j10 + j11)
        if not finite or _condition(j00, j01, j10, j11) > _MAX_CONDITION:
            return r0, r1, max(abs(e0), abs(e1)), evaluations, SINGULAR
        det = j00 * j11 - j01 * j10
        s0 = (-e0 * j11 + e1 * j01) / det
        s1 = (-e1 * j00 + e0 * j10) / det
        t0, t1, f0, f1 = r0, r1, e0, e1
        for _halving in range(_HALVINGS):
            t0, t1 = r0 + s0, r1 + s1
            f0, f1 = _residual(th0, ph0, t0, t1, end, p, u, dt, n)
            evaluations += 1
            if math.isfinite(f0 + f1) and max(abs(f0), abs(f1)) < max(abs(e0), abs(e1)):
                break
            s0, s1 = 0.5 * s0, 0.5 * s1
        r0, r1, e0, e1 = t0, t1, f0, f1
    err = max(abs(e0), abs(e1))
    ok = math.isfinite(e0 + e1) and err <= tol
    return r0, r1, err, evaluations, CONVERGED if ok else NOT_CONVERGED
