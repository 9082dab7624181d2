"""Double-support phases: polynomial CoM transitions between single supports.

Each horizontal CoM coordinate follows a polynomial in time that matches position,
velocity and acceleration at both ends (5th order), optionally with one more condition
(6th order): the point-mass ZMP ``p − z·p̈/g`` at mid-phase equal to a given point, which
keeps the ZMP near the middle of the support polygon. The CoM height is constant.

:func:`fit_double_support` is the ``multibody`` mode's version: a polynomial of higher
order (9th by default) that matches the same six boundary conditions and spends its
remaining coefficients on a least-squares fit of its ZMP, with the whole robot's IAMR
included, to a path between the two single-support ZMP references. With short double
supports or fast gaits the swing leg's momentum and the boundary accelerations push the
5th-order polynomial's ZMP far outside the feet; the fit keeps it inside.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
from numpy.polynomial import Polynomial
from numpy.typing import ArrayLike, NDArray

from ezr.planning.sampling import poly_samples

__all__ = ["DoubleSupport", "fit_double_support", "plan_double_support"]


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
        times = np.ascontiguousarray(tau, dtype=float).ravel()
        out = np.empty((times.size, 3, 2))
        for axis, poly in enumerate(self.polys):
            out[:, :, axis] = poly_samples(np.ascontiguousarray(poly.coef, dtype=float), times)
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
    rhs = np.vstack([s, e])
    if mid_zmp is not None:
        rhs = np.vstack([rhs, np.asarray(mid_zmp, dtype=float).reshape(1, 2)])
    ratio = None if mid_zmp is None else com_height / gravity
    coef = _conditions_inverse(float(duration), ratio) @ rhs
    polys = (Polynomial(coef[:, 0]), Polynomial(coef[:, 1]))
    return DoubleSupport(polys=polys, duration=float(duration))


@functools.lru_cache(maxsize=64)
def _conditions_inverse(duration: float, zmp_ratio: float | None) -> NDArray[np.float64]:
    """The inverse of a double support's conditions' matrix: a walk's are all alike.

    The conditions: both ends' p, ṗ, p̈, and with ``zmp_ratio`` = z/g the point-mass ZMP
    at mid-phase.
    """
    order = 5 if zmp_ratio is None else 6
    rows = [_boundary_rows(0.0, order), _boundary_rows(duration, order)]
    if zmp_ratio is not None:
        mid = _boundary_rows(duration / 2, order)
        rows.append((mid[0] - zmp_ratio * mid[2])[None, :])
    inverse: NDArray[np.float64] = np.linalg.inv(np.vstack(rows))
    inverse.flags.writeable = False
    return inverse


def fit_double_support(
    start: ArrayLike,
    end: ArrayLike,
    duration: float,
    *,
    com_height: float,
    gravity: float,
    tau: ArrayLike,
    zmp_target: ArrayLike,
    order: int = 9,
) -> DoubleSupport:
    """A CoM polynomial of one double support whose point-mass ZMP follows a target.

    The polynomial matches position, velocity and acceleration of (x, y) at both ends
    (six conditions per axis, so the phase joins its neighbours C²); its other
    ``order − 5`` coefficients minimize ``Σ |p(τ) − z p̈(τ)/g − target(τ)|²`` over the
    samples ``τ``. The boundary conditions are met exactly (null-space method); time is
    scaled to [0, 1] inside for conditioning.

    Args:
        start: (3, 2) position, velocity and acceleration of (x, y) at the start, world
            frame [m, m/s, m/s²].
        end: (3, 2) the same at the end.
        duration: phase length T [s].
        com_height: constant CoM height z [m].
        gravity: g [m/s²].
        tau: (K,) local sample times in [0, T] [s].
        zmp_target: (K, 2) the point-mass ZMP ``p − z p̈ / g`` wanted at ``tau`` [m]
            (for a ZMP path ``r(τ)`` with the IAMR ``L̇``: ``r + (L̇y, −L̇x) / (m g)``).
        order: polynomial order, at least 6.

    Returns:
        The fitted polynomials, in local time τ [s].
    """
    if order < 6:
        raise ValueError(f"order={order} must be >= 6 (5 leaves nothing to fit)")
    s = np.asarray(start, dtype=float).reshape(3, 2)
    e = np.asarray(end, dtype=float).reshape(3, 2)
    tau = np.asarray(tau, dtype=float).ravel()
    target = np.asarray(zmp_target, dtype=float).reshape(tau.size, 2)
    big_t = float(duration)
    bc, zmp_rows, null, reduced = _fit_matrices(order, big_t, com_height, gravity, tau.tobytes())
    k = np.arange(order + 1, dtype=float)
    polys = []
    for axis in range(2):
        rhs = np.array([*s[:, axis], *e[:, axis]])
        c_bc = np.linalg.lstsq(bc, rhs, rcond=None)[0]
        y = np.linalg.lstsq(reduced, target[:, axis] - zmp_rows @ c_bc, rcond=None)[0]
        c_sigma = c_bc + null @ y
        polys.append(Polynomial(c_sigma / big_t**k))  # back to local time τ
    return DoubleSupport(polys=(polys[0], polys[1]), duration=big_t)


@functools.lru_cache(maxsize=64)
def _fit_matrices(
    order: int, big_t: float, com_height: float, gravity: float, tau_bytes: bytes
) -> tuple[NDArray[np.float64], ...]:
    """A fit's matrices, alike for a walk's double supports of one length.

    The boundary conditions ``bc`` in scaled time, the point-mass ZMP's rows at the
    samples, the conditions' null space ``N`` and the ZMP rows on it.
    """
    tau = np.frombuffer(tau_bytes, dtype=float)
    # In scaled time σ = τ/T: dp/dτ = (dp/dσ)/T, d²p/dτ² = (d²p/dσ²)/T².
    scale = np.array([1.0, 1.0 / big_t, 1.0 / big_t**2])[:, None]
    bc = np.vstack([_boundary_rows(0.0, order) * scale, _boundary_rows(1.0, order) * scale])
    k = np.arange(order + 1, dtype=float)
    sigma = (tau / big_t)[:, None]
    power = sigma**k
    second = np.where(k >= 2, k * (k - 1) * sigma ** np.maximum(k - 2, 0), 0.0) / big_t**2
    zmp_rows = power - com_height / gravity * second
    # Null space of the boundary conditions: c = c_bc + N y.
    _, sv, vt = np.linalg.svd(bc)
    null = vt[len(sv) :].T
    matrices = (bc, zmp_rows, null, zmp_rows @ null)
    for matrix in matrices:
        matrix.flags.writeable = False
    return matrices
