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

from ezr.planning.dynamics_kernel import _inline, _jit, _rk4_into

__all__ = ["CONVERGED", "NOT_CONVERGED", "SINGULAR", "shoot"]

#: :func:`shoot`'s outcomes.
CONVERGED, SINGULAR, NOT_CONVERGED = 0, 1, 2
#: The Jacobian's condition number past which the shooting is singular.
_MAX_CONDITION = 1e12
#: The share of the tolerance the iteration aims for: a solution as close to the exact one
#: as the Newton-Raphson with differenced Jacobians reached (whose last step met the
#: tolerance by orders of magnitude), so that the plan does not depend on the method.
_INNER = 1e-3
#: Step halvings per Newton step before the step is taken anyway.
_HALVINGS = 20


@_jit
def _residual_into(
    th0: float, ph0: float, r0: float, r1: float, end: NDArray[np.float64],
    p: NDArray[np.float64], u: NDArray[np.float64], dt: float, n: int,
    out: NDArray[np.float64], vh: bool | None,
) -> tuple[float, float]:  # fmt: skip
    """The end position's miss of ``end`` from rates (r0, r1); the samples go into ``out``."""
    state = np.empty(4)
    state[0], state[1], state[2], state[3] = th0, ph0, r0, r1
    x, y = _rk4_into(state, p, u, dt, n, out, vh)
    return x - end[0], y - end[1]


@_inline
def _condition(a: float, b: float, c: float, d: float) -> float:
    """2-norm condition number of [[a, b], [c, d]] (its singular values' ratio)."""
    s = a * a + b * b + c * c + d * d
    det = abs(a * d - b * c)
    root = math.sqrt(max(s * s - 4.0 * det * det, 0.0))
    high, low = math.sqrt(0.5 * (s + root)), math.sqrt(max(0.5 * (s - root), 0.0))
    return math.inf if low == 0.0 else high / low


@_inline
def _fd_jacobian(
    th0: float, ph0: float, r0: float, r1: float, e0: float, e1: float,
    end: NDArray[np.float64], p: NDArray[np.float64], u: NDArray[np.float64], dt: float,
    n: int, fd_step: float, vh: bool | None,
) -> tuple[float, float, float, float]:  # fmt: skip
    scratch = np.empty((n + 1, 6))  # the differenced trajectories are not kept
    a0, a1 = _residual_into(th0, ph0, r0 + fd_step, r1, end, p, u, dt, n, scratch, vh)
    b0, b1 = _residual_into(th0, ph0, r0, r1 + fd_step, end, p, u, dt, n, scratch, vh)
    return (a0 - e0) / fd_step, (b0 - e0) / fd_step, (a1 - e1) / fd_step, (b1 - e1) / fd_step


@_jit
def shoot(
    th0: float, ph0: float, guess: NDArray[np.float64], end: NDArray[np.float64],
    p: NDArray[np.float64], u: NDArray[np.float64], dt: float, n: int, tol: float,
    max_iter: int, fd_step: float, jac0: NDArray[np.float64], out: NDArray[np.float64],
    vh: bool | None,
) -> tuple[float, float, float, int, int, bool]:  # fmt: skip
    """Initial rates (θ̇0, φ̇0) from (θ0, φ0) whose trajectory ends at ``end``.

    Newton-Raphson steps with step halving. The Jacobian starts as ``jac0`` (the linear
    inverted pendulum's, exact where the IAMR is zero) and is updated by Broyden's rank-one
    rule from each step's residual change; where a step cannot reduce the residual it is
    formed by forward differences (two integrations) and the step retried. A ``jac0`` of
    NaN starts from forward differences. Each integration at a candidate solution writes
    its samples (θ, φ, θ̇, φ̇, θ̈, φ̈) into ``out`` ((n + 1, 6)); the differenced ones do not.
    ``vh``: None where the height is constant (:func:`ezr.planning.dynamics.height_switch`).

    Returns:
        The rates, the end-position residual's largest component [m], the residual
        evaluations (RK4 integrations), the outcome (:data:`CONVERGED`,
        :data:`SINGULAR`, :data:`NOT_CONVERGED`) and whether ``out`` holds the returned
        rates' trajectory (else a rejected candidate's).
    """
    r0, r1 = guess[0], guess[1]
    e0, e1 = _residual_into(th0, ph0, r0, r1, end, p, u, dt, n, out, vh)
    kept = True
    evaluations = 1
    j00, j01, j10, j11 = jac0[0, 0], jac0[0, 1], jac0[1, 0], jac0[1, 1]
    differenced = not math.isfinite(j00 + j01 + j10 + j11)
    if differenced:
        j00, j01, j10, j11 = _fd_jacobian(th0, ph0, r0, r1, e0, e1, end, p, u, dt, n, fd_step,
                                          vh)  # fmt: skip
        evaluations += 2
    for _ in range(max_iter):
        if max(abs(e0), abs(e1)) <= _INNER * tol:
            break
        finite = math.isfinite(j00 + j01 + j10 + j11)
        if not finite or _condition(j00, j01, j10, j11) > _MAX_CONDITION:
            return r0, r1, max(abs(e0), abs(e1)), evaluations, SINGULAR, kept
        det = j00 * j11 - j01 * j10
        s0 = (-e0 * j11 + e1 * j01) / det
        s1 = (-e1 * j00 + e0 * j10) / det
        t0, t1, f0, f1 = r0, r1, e0, e1
        reduced = False
        for _halving in range(_HALVINGS):
            t0, t1 = r0 + s0, r1 + s1
            f0, f1 = _residual_into(th0, ph0, t0, t1, end, p, u, dt, n, out, vh)
            kept = False
            evaluations += 1
            if math.isfinite(f0 + f1) and max(abs(f0), abs(f1)) < max(abs(e0), abs(e1)):
                reduced = True
                break
            s0, s1 = 0.5 * s0, 0.5 * s1
        if not reduced and max(abs(e0), abs(e1)) <= tol:
            break  # as close as the integration resolves, and within the tolerance
        if not reduced and not differenced:  # the updated Jacobian misleads: difference it
            j00, j01, j10, j11 = _fd_jacobian(th0, ph0, r0, r1, e0, e1, end, p, u, dt, n,
                                              fd_step, vh)  # fmt: skip
            evaluations += 2
            differenced = True
            continue
        # Broyden: J += (Δf − J s) sᵀ / (sᵀ s), s the step taken.
        d0, d1 = t0 - r0, t1 - r1
        norm = d0 * d0 + d1 * d1
        if norm > 0.0:
            y0 = (f0 - e0) - (j00 * d0 + j01 * d1)
            y1 = (f1 - e1) - (j10 * d0 + j11 * d1)
            j00, j01 = j00 + y0 * d0 / norm, j01 + y0 * d1 / norm
            j10, j11 = j10 + y1 * d0 / norm, j11 + y1 * d1 / norm
        r0, r1, e0, e1 = t0, t1, f0, f1
        kept = True
    err = max(abs(e0), abs(e1))
    ok = math.isfinite(e0 + e1) and err <= tol
    return r0, r1, err, evaluations, CONVERGED if ok else NOT_CONVERGED, kept
