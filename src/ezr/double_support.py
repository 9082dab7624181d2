"""Double-support phases: polynomial CoM transitions between single supports.

Each horizontal CoM coordinate follows a polynomial in time that matches position,
velocity and acceleration at both ends (5th order), optionally with one more condition
(6th order): the point-mass ZMP ``p − z·p̈/g`` at mid-phase equal to a given point, which
keeps the ZMP near the middle of the support polygon. The CoM height is constant.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.polynomial import Polynomial
from numpy.typing import ArrayLike, NDArray

__all__ = ["DoubleSupport", "plan_double_support"]


@dataclass(frozen=True)
class DoubleSupport:
    """A polynomial transition of the CoM's (x, y) over ``duration`` seconds.

    Attributes:
        polys: one :class:`numpy.polynomial.Polynomial` per axis, in local time τ [s].
        duration: phase length [s].
    """

    polys: tuple[Polynomial, Polynomial]
    duration: float

    def evaluate(self, tau: ArrayLike) -> NDArray[np.float64]:
        """(len(τ), 3, 2) position, velocity and acceleration of (x, y) at local times τ."""
        tau = np.asarray(tau, dtype=float)
        out = np.empty((tau.size, 3, 2))
        for axis, poly in enumerate(self.polys):
            c = poly.coef
            for order in range(3):
                out[:, order, axis] = np.polynomial.polynomial.polyval(tau, c)
                c = np.polynomial.polynomial.polyder(c)
        return out


def _boundary_rows(tau: float, order: int) -> NDArray[np.float64]:
    """Rows mapping coefficients c_0..c_order to (p, ṗ, p̈) at τ."""
    k = np.arange(order + 1, dtype=float)
    p = tau**k
    dp = np.where(k >= 1, k * tau ** np.maximum(k - 1, 0), 0.0)
    ddp = np.where(k >= 2, k * (k - 1) * tau ** np.maximum(k - 2, 0), 0.0)
    return np.vstack([p, dp, ddp])


def plan_double_support(
    start: ArrayLike,
    end: ArrayLike,
    duration: float,
    *,
    com_height: float,
    gravity: float,
    mid_zmp: ArrayLike | None = None,
) -> DoubleSupport:
    """Plan the CoM polynomial of one double support.

    Args:
        start: (3, 2) position, velocity and acceleration of (x, y) at the start, world
            frame [m, m/s, m/s²].
        end: (3, 2) the same at the end.
        duration: phase length [s].
        com_height: constant CoM height z [m], for the ZMP condition.
        gravity: g [m/s²].
        mid_zmp: (2,) world point the point-mass ZMP passes through at mid-phase; given,
            the polynomials are of 6th order, otherwise of 5th.
    """
    s = np.asarray(start, dtype=float).reshape(3, 2)
    e = np.asarray(end, dtype=float).reshape(3, 2)
    order = 5 if mid_zmp is None else 6
    rows = [_boundary_rows(0.0, order), _boundary_rows(duration, order)]
    if mid_zmp is not None:
        mid = _boundary_rows(duration / 2, order)
        rows.append((mid[0] - com_height / gravity * mid[2])[None, :])
    a = np.vstack(rows)
    polys = []
    for axis in range(2):
        rhs = [*s[:, axis], *e[:, axis]]
        if mid_zmp is not None:
            rhs.append(float(np.asarray(mid_zmp, dtype=float)[axis]))
        polys.append(Polynomial(np.linalg.solve(a, np.array(rhs))))
    return DoubleSupport(polys=(polys[0], polys[1]), duration=float(duration))
