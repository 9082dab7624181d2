"""The compiled kernels of :mod:`ezr.planning.dynamics`: RK4 over the generated functions.

The parameter vector is :func:`ezr.planning.dynamics.pack_params`'s; the input series
:func:`ezr.planning.dynamics.input_series`'s.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, TypeVar, cast

import numpy as np
from numpy.typing import NDArray

from ezr.planning import _generated

F = TypeVar("F", bound=Callable[..., Any])

try:
    import numba

    def _jit(fn: F) -> F:
        return cast(F, numba.njit(cache=True, fastmath=False)(fn))

    def _inline(fn: F) -> F:
        """A small helper, compiled into each kernel that calls it rather than on its own.

        Each function compiled on its own costs a cold start 0.1-0.2 s of numba's fixed
        work (its pipeline, wrapper and cache entry) whatever its size.
        """
        return cast(F, numba.njit(cache=True, fastmath=False, inline="always")(fn))

except ImportError:  # pragma: no cover - numba is a declared dependency

    def _jit(fn: F) -> F:
        return fn

    _inline = _jit


#: Indices in the packed parameter vector: the ZMP reference (X, Y), the IAMR input
#: (L̇x_in, L̇y_in), the height's rates (ż, z̈), and the switches of a variable height and
#: of a moving ZMP (the height z is entry 0).
_ZX, _ZY, _IN_X, _IN_Y, _DZ, _DDZ, _VARIABLE, _MOVING = 12, 13, 16, 17, 18, 19, 20, 21
#: Columns of the input series: the IAMR input (0, 1); a variable height's (z, ż, z̈) at the
#: sample (2-4) and at the half step after it (5-7); a moving ZMP's (X, Y) at the sample
#: (8, 9) and the half step after it (10, 11).
_H, _H_MID, _ZMP, _ZMP_MID, _INPUT_COLUMNS = 2, 5, 8, 10, 12

_ss_system = _jit(_generated.ss_system)
_ss_iamr = _jit(_generated.ss_iamr)
_ss_kinematics = _jit(_generated.ss_kinematics)
_ss_system_vh = _jit(_generated.ss_system_vh)
_ss_iamr_vh = _jit(_generated.ss_iamr_vh)
_ss_kinematics_vh = _jit(_generated.ss_kinematics_vh)


@_inline
def _store(out: NDArray[np.float64], i: int, values: tuple[float, ...]) -> None:
    # Element by element: a tuple assigned to a row (``out[i] = values``) makes numba
    # compile its shape-mismatch error message, string formatting and all (2.6 s of a
    # cold start, for an error these fixed widths cannot raise).
    for j in range(len(values)):
        out[i, j] = values[j]


@_jit
def _accel(
    th: float, ph: float, dth: float, dph: float, p: NDArray[np.float64], vh: bool | None
) -> tuple[float, float]:
    # ``vh`` None (a walk at constant height): the variable height's system is never
    # compiled (numba drops the branch before typing); True: chosen by the parameters.
    if vh is None or p[_VARIABLE] == 0.0:
        a11, a12, a21, a22, b1, b2 = _ss_system(
            th, ph, dth, dph, p[0], p[1], p[2], p[3], p[4], p[5], p[6], p[7], p[8], p[9],
            p[10], p[11], p[12], p[13], p[14], p[15], p[16], p[17],
        )  # fmt: skip
    else:
        a11, a12, a21, a22, b1, b2 = _ss_system_vh(
            th, ph, dth, dph, p[0], p[1], p[2], p[3], p[4], p[5], p[6], p[7], p[8], p[9],
            p[10], p[11], p[12], p[13], p[14], p[15], p[16], p[17], p[18], p[19],
        )  # fmt: skip
    det = a11 * a22 - a12 * a21
    return (a22 * b1 - a12 * b2) / det, (a11 * b2 - a21 * b1) / det


@_inline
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


@_inline
def _set_stage(p: NDArray[np.float64], u: NDArray[np.float64], i: int, mid: bool) -> None:
    """A variable height's (z, ż, z̈) and a moving ZMP into the parameters.

    From row ``i`` of the input series: the sample's values, or with ``mid`` the half
    step's after it.
    """
    if p[_VARIABLE] != 0.0:
        c = _H_MID if mid else _H
        p[0], p[_DZ], p[_DDZ] = u[i, c], u[i, c + 1], u[i, c + 2]
    if p[_MOVING] != 0.0:
        c = _ZMP_MID if mid else _ZMP
        p[_ZX], p[_ZY] = u[i, c], u[i, c + 1]


@_jit
def _rk4_step(
    th: float, ph: float, dth: float, dph: float, ddth: float, ddph: float,
    p: NDArray[np.float64], u: NDArray[np.float64], i: int, dt: float, vh: bool | None,
) -> tuple[float, float, float, float]:  # fmt: skip
    """One RK4 step from sample ``i`` (its accelerations ``ddth``, ``ddph`` given)."""
    k1 = (dth, dph, ddth, ddph)
    p[_IN_X] = _midpoint(u, i, 0)
    p[_IN_Y] = _midpoint(u, i, 1)
    _set_stage(p, u, i, True)
    a2 = _accel(th + 0.5 * dt * k1[0], ph + 0.5 * dt * k1[1],
                dth + 0.5 * dt * k1[2], dph + 0.5 * dt * k1[3], p, vh)  # fmt: skip
    k2 = (dth + 0.5 * dt * k1[2], dph + 0.5 * dt * k1[3], a2[0], a2[1])
    a3 = _accel(th + 0.5 * dt * k2[0], ph + 0.5 * dt * k2[1],
                dth + 0.5 * dt * k2[2], dph + 0.5 * dt * k2[3], p, vh)  # fmt: skip
    k3 = (dth + 0.5 * dt * k2[2], dph + 0.5 * dt * k2[3], a3[0], a3[1])
    p[_IN_X] = u[i + 1, 0]
    p[_IN_Y] = u[i + 1, 1]
    _set_stage(p, u, i + 1, False)
    a4 = _accel(th + dt * k3[0], ph + dt * k3[1], dth + dt * k3[2], dph + dt * k3[3], p, vh)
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
    vh: bool | None,
) -> NDArray[np.float64]:
    out = np.empty((n + 1, 6))
    _rk4_into(state0, params, u, dt, n, out, vh)
    return out


@_jit
def _rk4_into(
    state0: NDArray[np.float64],
    params: NDArray[np.float64],
    u: NDArray[np.float64],
    dt: float,
    n: int,
    out: NDArray[np.float64],
    vh: bool | None,
) -> tuple[float, float]:
    # _rk4's samples written into ``out`` ((n + 1, 6)), and the end position (x, y): the
    # shooting's residual, its trajectory kept.
    p = params.copy()
    th, ph, dth, dph = state0[0], state0[1], state0[2], state0[3]
    for i in range(n + 1):
        p[_IN_X] = u[i, 0]
        p[_IN_Y] = u[i, 1]
        _set_stage(p, u, i, False)
        ddth, ddph = _accel(th, ph, dth, dph, p, vh)
        out[i, 0] = th
        out[i, 1] = ph
        out[i, 2] = dth
        out[i, 3] = dph
        out[i, 4] = ddth
        out[i, 5] = ddph
        if i == n:
            break
        th, ph, dth, dph = _rk4_step(th, ph, dth, dph, ddth, ddph, p, u, i, dt, vh)
    x, y, _, _, _, _ = _ss_kinematics(th, ph, 0.0, 0.0, 0.0, 0.0, p[0])
    return x, y


@_jit
def _kinematics_many(
    traj: NDArray[np.float64], heights: NDArray[np.float64], vh: bool | None
) -> NDArray[np.float64]:
    # heights: (1, 3) a constant height (``vh`` None), or (len(traj), 3) (z, ż, z̈) at
    # every sample.
    out = np.empty((traj.shape[0], 6))
    for i in range(traj.shape[0]):
        if vh is None or heights.shape[0] == 1:
            row = _ss_kinematics(
                traj[i, 0], traj[i, 1], traj[i, 2], traj[i, 3], traj[i, 4], traj[i, 5],
                heights[0, 0],
            )  # fmt: skip
        else:
            row = _ss_kinematics_vh(
                traj[i, 0], traj[i, 1], traj[i, 2], traj[i, 3], traj[i, 4], traj[i, 5],
                heights[i, 0], heights[i, 1], heights[i, 2],
            )  # fmt: skip
        _store(out, i, row)
    return out


@_jit
def _iamr_many(
    traj: NDArray[np.float64], params: NDArray[np.float64], u: NDArray[np.float64],
    vh: bool | None,
) -> NDArray[np.float64]:  # fmt: skip
    out = np.empty((traj.shape[0], 3))
    p = params.copy()
    for i in range(traj.shape[0]):
        _set_stage(p, u, i, False)
        if vh is None or p[_VARIABLE] == 0.0:
            row = _ss_iamr(
                traj[i, 0], traj[i, 1], traj[i, 2], traj[i, 3], traj[i, 4], traj[i, 5],
                p[0], p[1], p[2], p[3], p[4], p[5], p[6], p[7], p[8], p[9],
                p[10], p[11], p[12], p[13], p[14], p[15], u[i, 0], u[i, 1],
            )  # fmt: skip
        else:
            row = _ss_iamr_vh(
                traj[i, 0], traj[i, 1], traj[i, 2], traj[i, 3], traj[i, 4], traj[i, 5],
                p[0], p[1], p[2], p[3], p[4], p[5], p[6], p[7], p[8], p[9],
                p[10], p[11], p[12], p[13], p[14], p[15], u[i, 0], u[i, 1], p[18], p[19],
            )  # fmt: skip
        _store(out, i, row)
    return out
