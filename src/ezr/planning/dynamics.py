"""Single-support dynamics of Eulerian ZMP Resolution, compiled for speed.

The CoM is described in spherical coordinates (θ, φ) about the support foot's sole
center at a constant height ``z`` (paper (3)-(5)). Given a constant ZMP reference, the
ZMP equations (13) with the IAMR from Euler's equations are linear in θ̈ and φ̈; the
coefficients come from the sympy derivation in :mod:`ezr.planning.derivation`, generated into
``_generated.py``. This module compiles those functions with numba (when it is
installed; otherwise they run as plain Python) and integrates them with a fixed-step
4th-order Runge-Kutta scheme whose every stage uses the inertia at that stage's state.

Why numba: the per-sample work is about a hundred scalar operations, so the cost is all
interpreter overhead; compiling the generated scalar code keeps it readable, leaves the
sympy output as the single source of truth, and runs a 1 ms sample in well under a
microsecond. Compiled functions are cached on disk after the first run.

State vectors are ``(θ, φ, θ̇, φ̇)`` [rad, rad, rad/s, rad/s]. The parameter vector
``params`` is packed by :func:`pack_params` in the order of
:data:`ezr.planning.derivation.PARAMETER_NAMES`. An IAMR *input* (L̇x, L̇y), a time series given
from outside (the whole robot's centroidal angular momentum rate in the ``multibody``
mode), is added to the mode's own IAMR; the RK4 stages between samples use its cubic
interpolation.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, TypeVar, cast

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ezr.params import IamrMode
from ezr.planning import _generated

__all__ = [
    "IAMR_WEIGHTS",
    "accelerations",
    "cartesian_to_spherical",
    "com_kinematics",
    "iamr",
    "input_series",
    "integrate",
    "pack_params",
]

F = TypeVar("F", bound=Callable[..., Any])

try:
    import numba

    def _jit(fn: F) -> F:
        return cast(F, numba.njit(cache=True, fastmath=False)(fn))

except ImportError:  # pragma: no cover - numba is a declared dependency

    def _jit(fn: F) -> F:
        return fn


#: Weights (w_euler, w_rate) of the one-body IAMR terms for each mode; ``multibody``
#: has none of its own: its IAMR is the input, the whole robot's centroidal L̇.
IAMR_WEIGHTS: dict[str, tuple[float, float]] = {
    "euler": (1.0, 0.0),
    "euler_inertia_rate": (1.0, 1.0),
    "zero": (0.0, 0.0),
    "multibody": (0.0, 0.0),
}

#: Indices of the IAMR input (L̇x_in, L̇y_in) in the packed parameter vector.
_IN_X, _IN_Y = 16, 17

_ss_system = _jit(_generated.ss_system)
_ss_iamr = _jit(_generated.ss_iamr)
_ss_kinematics = _jit(_generated.ss_kinematics)


def pack_params(
    *,
    com_height: float,
    com_init: ArrayLike,
    mass: float,
    gravity: float,
    inertia_init: ArrayLike,
    zmp: ArrayLike,
    iamr_mode: IamrMode,
) -> NDArray[np.float64]:
    """Pack the single-support parameters into the vector the compiled code takes.

    Args:
        com_height: constant CoM height z above the sole [m].
        com_init: (3,) CoM position (x0, y0, z0) at the start of the phase, support-foot
            frame [m]; the inertia update (11) is measured from it.
        mass: total mass m [kg].
        gravity: g [m/s²].
        inertia_init: (3, 3) inertia tensor about the CoM at the standing posture [kg·m²].
        zmp: (2,) constant ZMP reference in the support-foot frame [m].
        iamr_mode: one of ``euler``, ``euler_inertia_rate``, ``zero``, ``multibody``.

    Returns:
        (18,) parameter vector; the last two entries, the IAMR input, are 0 here and
        set per RK4 stage by :func:`integrate`.
    """
    p0 = np.asarray(com_init, dtype=float).reshape(3)
    inertia = np.asarray(inertia_init, dtype=float).reshape(3, 3)
    w_euler, w_rate = IAMR_WEIGHTS[iamr_mode]
    zmp_xy = np.asarray(zmp, dtype=float).reshape(2)
    return np.array(
        [
            com_height,
            p0[0],
            p0[1],
            p0[2],
            mass,
            gravity,
            inertia[0, 0],
            inertia[1, 1],
            inertia[2, 2],
            inertia[0, 1],
            inertia[0, 2],
            inertia[1, 2],
            zmp_xy[0],
            zmp_xy[1],
            w_euler,
            w_rate,
            0.0,
            0.0,
        ]
    )


@_jit
def _accel(
    th: float, ph: float, dth: float, dph: float, p: NDArray[np.float64]
) -> tuple[float, float]:
    a11, a12, a21, a22, b1, b2 = _ss_system(
        th, ph, dth, dph, p[0], p[1], p[2], p[3], p[4], p[5], p[6], p[7], p[8], p[9],
        p[10], p[11], p[12], p[13], p[14], p[15], p[16], p[17],
    )  # fmt: skip
    det = a11 * a22 - a12 * a21
    return (a22 * b1 - a12 * b2) / det, (a11 * b2 - a21 * b1) / det


@_jit
def _midpoint(u: NDArray[np.float64], i: int, axis: int) -> float:
    # Cubic Lagrange interpolation of the input at t_i + dt/2: centred on samples
    # i-1 … i+2, one-sided in the first and last intervals; linear for fewer than 4 samples.
    n = u.shape[0] - 1
    if n < 3:
        return 0.5 * (u[i, axis] + u[i + 1, axis])
    if i == 0:
        return (5.0 * u[0, axis] + 15.0 * u[1, axis] - 5.0 * u[2, axis] + u[3, axis]) / 16.0
    if i == n - 1:
        return (u[n - 3, axis] - 5.0 * u[n - 2, axis] + 15.0 * u[n - 1, axis]
                + 5.0 * u[n, axis]) / 16.0  # fmt: skip
    return (-u[i - 1, axis] + 9.0 * u[i, axis] + 9.0 * u[i + 1, axis] - u[i + 2, axis]) / 16.0


@_jit
def _rk4_step(
    th: float, ph: float, dth: float, dph: float, ddth: float, ddph: float,
    p: NDArray[np.float64], u: NDArray[np.float64], i: int, dt: float,
) -> tuple[float, float, float, float]:  # fmt: skip
    """One RK4 step from sample ``i`` (its accelerations ``ddth``, ``ddph`` given)."""
    k1 = (dth, dph, ddth, ddph)
    p[_IN_X] = _midpoint(u, i, 0)
    p[_IN_Y] = _midpoint(u, i, 1)
    a2 = _accel(th + 0.5 * dt * k1[0], ph + 0.5 * dt * k1[1],
                dth + 0.5 * dt * k1[2], dph + 0.5 * dt * k1[3], p)  # fmt: skip
    k2 = (dth + 0.5 * dt * k1[2], dph + 0.5 * dt * k1[3], a2[0], a2[1])
    a3 = _accel(th + 0.5 * dt * k2[0], ph + 0.5 * dt * k2[1],
                dth + 0.5 * dt * k2[2], dph + 0.5 * dt * k2[3], p)  # fmt: skip
    k3 = (dth + 0.5 * dt * k2[2], dph + 0.5 * dt * k2[3], a3[0], a3[1])
    p[_IN_X] = u[i + 1, 0]
    p[_IN_Y] = u[i + 1, 1]
    a4 = _accel(th + dt * k3[0], ph + dt * k3[1], dth + dt * k3[2], dph + dt * k3[3], p)
    k4 = (dth + dt * k3[2], dph + dt * k3[3], a4[0], a4[1])
    return (
        th + dt / 6.0 * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0]),
        ph + dt / 6.0 * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1]),
        dth + dt / 6.0 * (k1[2] + 2.0 * k2[2] + 2.0 * k3[2] + k4[2]),
        dph + dt / 6.0 * (k1[3] + 2.0 * k2[3] + 2.0 * k3[3] + k4[3]),
    )


@_jit
def _rk4(
    state0: NDArray[np.float64],
    params: NDArray[np.float64],
    u: NDArray[np.float64],
    dt: float,
    n: int,
) -> NDArray[np.float64]:
    out = np.empty((n + 1, 6))
    p = params.copy()
    th, ph, dth, dph = state0[0], state0[1], state0[2], state0[3]
    for i in range(n + 1):
        p[_IN_X] = u[i, 0]
        p[_IN_Y] = u[i, 1]
        ddth, ddph = _accel(th, ph, dth, dph, p)
        out[i, 0] = th
        out[i, 1] = ph
        out[i, 2] = dth
        out[i, 3] = dph
        out[i, 4] = ddth
        out[i, 5] = ddph
        if i == n:
            break
        th, ph, dth, dph = _rk4_step(th, ph, dth, dph, ddth, ddph, p, u, i, dt)
    return out


@_jit
def _rk4_end(
    state0: NDArray[np.float64],
    params: NDArray[np.float64],
    u: NDArray[np.float64],
    dt: float,
    n: int,
) -> tuple[float, float]:
    # The end position (x, y) only: what the shooting solver needs, without the samples
    # (the same steps as _rk4's, so the same end).
    p = params.copy()
    th, ph, dth, dph = state0[0], state0[1], state0[2], state0[3]
    for i in range(n):
        p[_IN_X] = u[i, 0]
        p[_IN_Y] = u[i, 1]
        ddth, ddph = _accel(th, ph, dth, dph, p)
        th, ph, dth, dph = _rk4_step(th, ph, dth, dph, ddth, ddph, p, u, i, dt)
    x, y, _, _, _, _ = _ss_kinematics(th, ph, 0.0, 0.0, 0.0, 0.0, p[0])
    return x, y


@_jit
def _kinematics_many(traj: NDArray[np.float64], z: float) -> NDArray[np.float64]:
    out = np.empty((traj.shape[0], 6))
    for i in range(traj.shape[0]):
        out[i] = _ss_kinematics(
            traj[i, 0], traj[i, 1], traj[i, 2], traj[i, 3], traj[i, 4], traj[i, 5], z
        )
    return out


@_jit
def _iamr_many(
    traj: NDArray[np.float64], p: NDArray[np.float64], u: NDArray[np.float64]
) -> NDArray[np.float64]:
    out = np.empty((traj.shape[0], 3))
    for i in range(traj.shape[0]):
        out[i] = _ss_iamr(
            traj[i, 0], traj[i, 1], traj[i, 2], traj[i, 3], traj[i, 4], traj[i, 5],
            p[0], p[1], p[2], p[3], p[4], p[5], p[6], p[7], p[8], p[9],
            p[10], p[11], p[12], p[13], p[14], p[15], u[i, 0], u[i, 1],
        )  # fmt: skip
    return out


def input_series(iamr_input: ArrayLike | None, n: int) -> NDArray[np.float64]:
    """The IAMR input of ``n`` RK4 steps as a (n + 1, 2) array (zeros when omitted).

    Raises:
        ValueError: the input is not finite or not of shape (n + 1, 2).
    """
    if iamr_input is None:
        return np.zeros((n + 1, 2))
    u = np.ascontiguousarray(iamr_input, dtype=float)
    if u.shape != (n + 1, 2) or not np.all(np.isfinite(u)):
        raise ValueError(f"iamr_input must be finite of shape ({n + 1}, 2): got {u.shape}")
    return u


def accelerations(
    state: ArrayLike, params: NDArray[np.float64], iamr_input: ArrayLike = (0.0, 0.0)
) -> tuple[float, float]:
    """Solve the 2×2 ZMP system for (θ̈, φ̈) [rad/s²] at one state (θ, φ, θ̇, φ̇).

    Args:
        state: (4,) (θ, φ, θ̇, φ̇) [rad, rad/s].
        params: packed parameters (:func:`pack_params`).
        iamr_input: (2,) IAMR input (L̇x, L̇y) about the CoM added to the mode's own [N·m].
    """
    th, ph, dth, dph = np.asarray(state, dtype=float).reshape(4)
    p = params.copy()
    p[_IN_X], p[_IN_Y] = np.asarray(iamr_input, dtype=float).reshape(2)
    return _accel(th, ph, dth, dph, p)


def integrate(
    state0: ArrayLike,
    params: NDArray[np.float64],
    dt: float,
    n: int,
    iamr_input: ArrayLike | None = None,
) -> NDArray[np.float64]:
    """Integrate single support with RK4 for ``n`` steps of ``dt`` [s].

    Args:
        state0: (4,) initial (θ, φ, θ̇, φ̇) [rad, rad/s].
        params: packed parameters (:func:`pack_params`).
        dt: step [s].
        n: number of steps.
        iamr_input: (n + 1, 2) IAMR input (L̇x, L̇y) about the CoM at the samples, added to
            the mode's own IAMR [N·m] (zero when omitted). The RK4 stages at mid-step use
            its cubic Lagrange interpolation (samples i−1 … i+2; one-sided in the first and
            last steps), so an input sampled from a smooth IAMR is followed to O(dt⁴).

    Returns:
        (n + 1, 6) samples of (θ, φ, θ̇, φ̇, θ̈, φ̈), the first being ``state0``.
    """
    s0 = np.asarray(state0, dtype=float).reshape(4)
    return _rk4(s0, params, input_series(iamr_input, int(n)), float(dt), int(n))


def com_kinematics(traj: NDArray[np.float64], com_height: float) -> NDArray[np.float64]:
    """CoM (x, y, ẋ, ẏ, ẍ, ÿ) in the support-foot frame for (θ, φ, θ̇, φ̇, θ̈, φ̈) samples."""
    return _kinematics_many(np.ascontiguousarray(traj, dtype=float), float(com_height))


def iamr(
    traj: NDArray[np.float64], params: NDArray[np.float64], iamr_input: ArrayLike | None = None
) -> NDArray[np.float64]:
    """IAMR (L̇x, L̇y, L̇z) about the CoM [N·m] at (θ, φ, θ̇, φ̇, θ̈, φ̈) samples.

    The mode's own IAMR plus ``iamr_input`` ((len(traj), 2), zero when omitted).
    """
    traj = np.ascontiguousarray(traj, dtype=float)
    return _iamr_many(traj, params, input_series(iamr_input, traj.shape[0] - 1))


def cartesian_to_spherical(x: float, y: float, com_height: float) -> tuple[float, float]:
    """(θ, φ) [rad] of the CoM at (x, y, com_height) in the support-foot frame."""
    phi = math.atan2(y, com_height)
    theta = math.atan2(x * math.cos(phi), com_height)
    return theta, phi
