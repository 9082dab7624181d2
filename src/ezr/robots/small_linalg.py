"""Small dense matrices, compiled: inverse, solve, the damped least-squares step, 1-norm.

For the IK kernels' 6×6 Jacobians, where LAPACK's call overhead and the allocations
are most of the cost.
"""

from __future__ import annotations

import numba
import numpy as np
from numpy.typing import NDArray

__all__ = [
    "copy_into", "damped_step", "inverse", "inverse_into", "max_abs", "norm1", "solve_into",
    "sum_squares",
]  # fmt: skip

_FloatArray = NDArray[np.float64]


@numba.njit(cache=True)
def inverse(a: _FloatArray) -> tuple[_FloatArray, bool]:
    """Inverse of a small square matrix; returns it and whether ``a`` was invertible."""
    inv = np.empty_like(a)
    ok = inverse_into(a, a.copy(), inv)
    return inv, ok


@numba.njit(cache=True, inline="always")
def _pivot(m: _FloatArray, col: int) -> int:
    """The row at or below ``col`` of the largest ``|m[row, col]|`` (the partial pivot).

    -1 where that is zero or not finite: the matrix is singular.
    """
    piv = col
    big = abs(m[col, col])
    for r in range(col + 1, m.shape[0]):
        if abs(m[r, col]) > big:
            big = abs(m[r, col])
            piv = r
    return piv if big != 0.0 and np.isfinite(big) else -1


@numba.njit(cache=True)
def inverse_into(a: _FloatArray, m: _FloatArray, inv: _FloatArray) -> bool:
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
        piv = _pivot(m, col)
        if piv < 0:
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
def solve_into(a: _FloatArray, b: _FloatArray, m: _FloatArray, x: _FloatArray) -> bool:
    """Solve ``a x = b`` into ``x`` by Gaussian elimination with partial pivoting.

    ``m`` is scratch of ``a``'s shape. Returns whether ``a`` was invertible (a zero pivot
    makes it false). For a 15×15 system, 0.5 µs against LAPACK's 4.8 µs through numba.
    """
    n = a.shape[0]
    for r in range(n):
        x[r] = b[r]
        for c in range(n):
            m[r, c] = a[r, c]
    for col in range(n):
        piv = _pivot(m, col)
        if piv < 0:
            return False
        if piv != col:
            for c in range(col, n):
                m[col, c], m[piv, c] = m[piv, c], m[col, c]
            x[col], x[piv] = x[piv], x[col]
        for r in range(col + 1, n):
            f = m[r, col] / m[col, col]
            if f != 0.0:
                for c in range(col + 1, n):
                    m[r, c] -= f * m[col, c]
                x[r] -= f * x[col]
    for r in range(n - 1, -1, -1):
        acc = x[r]
        for c in range(r + 1, n):
            acc -= m[r, c] * x[c]
        x[r] = acc / m[r, r]
    return True


@numba.njit(cache=True)
def copy_into(dst: _FloatArray, src: _FloatArray) -> None:
    """``dst[:] = src`` for vectors of one length, as a loop.

    An array assigned to a slice makes numba compile its shape-mismatch message (string
    formatting and all: 2.6 s of a cold start); a loop has no message to build.
    """
    for i in range(dst.shape[0]):
        dst[i] = src[i]


@numba.njit(cache=True)
def max_abs(v: _FloatArray) -> float:
    """``np.max(np.abs(v))`` of a non-empty vector (NaN if it holds one), as a loop.

    The loop compiles in a fraction of what the array expression and numba's reduction
    take (a second of a cold start); the value is the same.
    """
    best = 0.0
    for x in v:
        a = abs(x)
        if a != a:
            return a
        if a > best:
            best = a
    return best


@numba.njit(cache=True)
def sum_squares(v: _FloatArray) -> float:
    """``np.sum(v * v)`` of a vector, as numba sums it: in order, one product at a time."""
    total = 0.0
    for x in v:
        total += x * x
    return total


@numba.njit(cache=True)
def norm1(a: _FloatArray) -> float:
    """The 1-norm of a matrix: its largest column sum of absolute values."""
    best = 0.0
    for c in range(a.shape[1]):
        s = 0.0
        for r in range(a.shape[0]):
            s += abs(a[r, c])
        best = max(best, s)
    return best


@numba.njit(cache=True)
def damped_step(jac: _FloatArray, res: _FloatArray, lam2: float) -> tuple[_FloatArray, bool]:
    """The Levenberg-Marquardt step ``dx`` of ``(JᵀJ + λ² I) dx = Jᵀ r``.

    ``jac`` (m, n), ``res`` (m,), ``lam2`` = λ² > 0. Where ``J`` loses rank (a straight
    knee) the step stays bounded: along a singular direction of ``J`` it vanishes with the
    singular value instead of growing as its inverse. Returns ``dx`` (n,) and whether the
    damped matrix was invertible.
    """
    m, n = jac.shape
    a = np.empty((n, n))
    g = np.empty(n)
    for i in range(n):
        acc = 0.0
        for r in range(m):
            acc += jac[r, i] * res[r]
        g[i] = acc
        for j in range(n):
            acc = 0.0
            for r in range(m):
                acc += jac[r, i] * jac[r, j]
            a[i, j] = acc
        a[i, i] += lam2
    dx = np.empty(n)
    ok = solve_into(a, g, np.empty((n, n)), dx)
    return dx, ok
