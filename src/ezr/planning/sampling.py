"""The planner's per-sample work, compiled: polynomials, smoothsteps and swing feet.

Each kernel fills a whole phase's samples in one call, so that sampling a walk costs a
few calls per phase rather than a few dozen numpy operations: a polynomial's value and
first two derivatives by Horner's rule (:func:`poly_samples`, the derivative
coefficients formed as :func:`numpy.polynomial.polynomial.polyder` forms them), the
quintic smoothstep and its derivatives (:func:`smoothstep_samples`), and the swing
foot's position, velocity and acceleration (:func:`swing_samples`, the formulas of
:mod:`ezr.planning.swing`), and the whole walk's ZMP path between the feet
(:func:`zmp_path_samples`, :mod:`ezr.planning.lipm_boundaries`').
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ezr.planning.dynamics_kernel import _inline, _jit

__all__ = ["poly_samples", "smoothstep_samples", "swing_samples", "tridiagonal_solve",
           "zmp_path_samples"]  # fmt: skip


@_inline
def _horner(c: NDArray[np.float64], x: float) -> float:
    value = c[c.size - 1]
    for i in range(c.size - 2, -1, -1):
        value = c[i] + value * x
    return value


@_jit
def poly_samples(coef: NDArray[np.float64], tau: NDArray[np.float64]) -> NDArray[np.float64]:
    """(len(τ), 3) value, first and second derivative of a polynomial at ``tau``.

    Args:
        coef: (k,) coefficients, lowest power first (``numpy.polynomial`` order).
        tau: (N,) points.
    """
    k = coef.size
    d1 = np.zeros(max(k - 1, 1))
    d2 = np.zeros(max(k - 2, 1))
    for i in range(1, k):
        d1[i - 1] = coef[i] * i
    for i in range(1, k - 1):
        d2[i - 1] = d1[i] * i
    out = np.empty((tau.size, 3))
    for j in range(tau.size):
        out[j, 0] = _horner(coef, tau[j])
        out[j, 1] = _horner(d1, tau[j])
        out[j, 2] = _horner(d2, tau[j])
    return out


@_inline
def _smoothstep(u: float) -> tuple[float, float, float]:
    u = min(max(u, 0.0), 1.0)
    u2 = u * u
    u3 = u2 * u
    return (
        10.0 * u3 - 15.0 * u3 * u + 6.0 * u3 * u2,
        30.0 * u2 - 60.0 * u3 + 30.0 * u2 * u2,
        60.0 * u - 180.0 * u2 + 120.0 * u3,
    )


@_jit
def smoothstep_samples(u: NDArray[np.float64]) -> NDArray[np.float64]:
    """(3, N) value, first and second derivative of ``10u³ − 15u⁴ + 6u⁵`` on [0, 1]."""
    out = np.empty((3, u.size))
    for j in range(u.size):
        out[0, j], out[1, j], out[2, j] = _smoothstep(u[j])
    return out


@_jit
def swing_samples(
    p0: NDArray[np.float64], p1: NDArray[np.float64], height: float, duration: float,
    tau: NDArray[np.float64], rise: float,
) -> NDArray[np.float64]:  # fmt: skip
    """(N, 3, 3) the swing sole's position, velocity and acceleration at ``tau``.

    :func:`ezr.planning.swing.swing_trajectory`'s formulas: the smoothstep blend of the
    two footholds and a lift that rises over ``rise`` of the swing and falls over its
    last ``rise``.
    """
    out = np.empty((tau.size, 3, 3))
    rt = rise * duration
    for j in range(tau.size):
        s = min(max(tau[j] / duration, 0.0), 1.0)
        b0, b1, b2 = _smoothstep(s)
        b1, b2 = b1 / duration, b2 / (duration * duration)
        u0, u1, u2 = _smoothstep(s / rise)
        u1, u2 = u1 / rt, u2 / (rt * rt)
        d0, d1, d2 = _smoothstep((1.0 - s) / rise)
        d1, d2 = -d1 / rt, d2 / (rt * rt)
        lift = (height * (u0 * d0), height * (u1 * d0 + u0 * d1),
                height * (u2 * d0 + 2.0 * u1 * d1 + u0 * d2))  # fmt: skip
        for axis in range(3):
            delta = p1[axis] - p0[axis]
            out[j, 0, axis] = b0 * delta + p0[axis]
            out[j, 1, axis] = b1 * delta
            out[j, 2, axis] = b2 * delta
        for order in range(3):
            out[j, order, 2] += lift[order]
    return out


@_jit
def zmp_path_samples(
    n: int, ends: NDArray[np.int64], begins: NDArray[np.int64], leave: NDArray[np.float64],
    arrive: NDArray[np.float64], refs: NDArray[np.float64], travels: NDArray[np.float64],
    m_ss: NDArray[np.int64],
) -> NDArray[np.float64]:  # fmt: skip
    """(n, 2) the ZMP path: a smoothstep from each reference to the next between the feet.

    Between sample ``ends[k]`` and ``begins[k]`` the path runs from ``leave[k]`` to
    ``arrive[k + 1]``; the single support ``k`` from ``begins[k]`` holds ``refs[k + 1]``
    for ``m_ss[k]`` samples, or moves from ``arrive[k + 1]`` by ``travels[k]`` when
    ``travels`` has a row per single support.
    """
    path = np.empty((n, 2))
    moving = travels.shape[0] > 0
    for k in range(ends.size):
        a, b = ends[k], begins[k]
        span = max(b - a, 1)
        for i in range(a, b + 1):
            blend = _smoothstep((i - a) / span)[0]
            for axis in range(2):
                path[i, axis] = (1.0 - blend) * leave[k, axis] + blend * arrive[k + 1, axis]
        if k < m_ss.size:
            m = m_ss[k]
            for j in range(m + 1):
                for axis in range(2):
                    if moving:
                        path[b + j, axis] = arrive[k + 1, axis] + (j / m) * travels[k, axis]
                    else:
                        path[b + j, axis] = refs[k + 1, axis]
    return path


@_jit
def tridiagonal_solve(
    lower: NDArray[np.float64], diagonal: NDArray[np.float64], upper: NDArray[np.float64],
    rhs: NDArray[np.float64],
) -> NDArray[np.float64]:  # fmt: skip
    """(N, K) the solution of a tridiagonal system: LAPACK's ``dgtsv``, operation for operation.

    Gaussian elimination with partial pivoting between neighbouring rows (the
    interchanges and their fill-in as ``dgtsv`` makes them), then back substitution; what
    :func:`scipy.linalg.solve_banded` gives for ``(1, 1)`` bands, to the bit, without its
    call's overhead (0.15 ms on a walk's 3,400 samples, against 20 µs here).

    Args:
        lower: (N - 1,) the sub-diagonal, ``a[i + 1, i]``.
        diagonal: (N,) the diagonal.
        upper: (N - 1,) the super-diagonal, ``a[i, i + 1]``.
        rhs: (N, K) the right-hand sides.

    Raises:
        ZeroDivisionError: the matrix is singular (a zero pivot).
    """
    n, k = rhs.shape
    dl, d, du = lower.copy(), diagonal.copy(), upper.copy()
    du2 = np.zeros(max(n - 2, 0))
    b = rhs.copy()
    for i in range(n - 1):
        if abs(d[i]) >= abs(dl[i]):  # no row interchange
            if d[i] == 0.0:
                raise ZeroDivisionError("singular tridiagonal matrix")
            fact = dl[i] / d[i]
            d[i + 1] = d[i + 1] - fact * du[i]
            for j in range(k):
                b[i + 1, j] = b[i + 1, j] - fact * b[i, j]
            if i < n - 2:
                du2[i] = 0.0
        else:  # interchange rows i and i + 1
            fact = d[i] / dl[i]
            d[i] = dl[i]
            temp = d[i + 1]
            d[i + 1] = du[i] - fact * temp
            if i < n - 2:
                du2[i] = du[i + 1]
                du[i + 1] = -fact * du2[i]
            du[i] = temp
            for j in range(k):
                temp = b[i, j]
                b[i, j] = b[i + 1, j]
                b[i + 1, j] = temp - fact * b[i + 1, j]
    if d[n - 1] == 0.0:
        raise ZeroDivisionError("singular tridiagonal matrix")
    for j in range(k):
        b[n - 1, j] = b[n - 1, j] / d[n - 1]
        if n > 1:
            b[n - 2, j] = (b[n - 2, j] - du[n - 2] * b[n - 1, j]) / d[n - 2]
        for i in range(n - 3, -1, -1):
            b[i, j] = (b[i, j] - du[i] * b[i + 1, j] - du2[i] * b[i + 2, j]) / d[i]
    return b
