"""The ``zero`` mode's single support in closed form: the linear inverted pendulum, exactly.

With no IAMR (``zero``), a constant CoM height ``z`` and a constant ZMP ``p``, the ZMP
equations (13) are the linear inverted pendulum's ``c̈ = ω² (c − p)``, ``ω² = g / z``, on
each horizontal axis, whatever the spherical coordinates: the CoM from ``c0`` reaching
``c1`` after ``T`` is

    c(t) = p + (c0 − p) cosh ωt + (v0 / ω) sinh ωt,
    v0 = ω (c1 − p − (c0 − p) cosh ωT) / sinh ωT,

which the RK4 shooting of :func:`ezr.planning.single_support.solve_single_support`
approximates (to its ``shooting_tol_m`` at the end, RK4's error between). The spherical
coordinates of the support-foot frame (``φ = atan2(y, z)``, ``θ = atan(x / √(y² + z²))``)
and their rates follow from the Cartesian motion by the chain rule. Compiled: one pass
over the samples.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numpy.typing import NDArray

__all__ = ["lipm_phase"]

_FloatArray = NDArray[np.float64]


@numba.njit(cache=True)
def lipm_phase(
    start: _FloatArray,
    end: _FloatArray,
    zmp: _FloatArray,
    omega: float,
    dt: float,
    n: int,
    height: float,
) -> tuple[_FloatArray, _FloatArray]:
    """The pendulum's phase of ``n`` steps of ``dt`` from ``start`` to ``end`` about ``zmp``.

    ``start``, ``end``, ``zmp``: (2,) in the support-foot frame [m]; ``height`` the CoM's
    [m]. Returns the (n + 1, 6) spherical samples (θ, φ, θ̇, φ̇, θ̈, φ̈) and the (n + 1, 3, 3)
    CoM position, velocity and acceleration (axis 1; the height's column included).
    """
    duration = n * dt
    v0 = np.empty(2)
    for a in range(2):
        v0[a] = omega * (end[a] - zmp[a] - (start[a] - zmp[a]) * math.cosh(omega * duration))
        v0[a] /= math.sinh(omega * duration)
    traj = np.empty((n + 1, 6))
    com = np.zeros((n + 1, 3, 3))
    z = height
    for i in range(n + 1):
        ch, sh = math.cosh(omega * i * dt), math.sinh(omega * i * dt)
        for a in range(2):
            c = zmp[a] + (start[a] - zmp[a]) * ch + v0[a] / omega * sh
            com[i, 0, a] = c
            com[i, 1, a] = (start[a] - zmp[a]) * omega * sh + v0[a] * ch
            com[i, 2, a] = omega * omega * (c - zmp[a])
        com[i, 0, 2] = z
        x, y = com[i, 0, 0], com[i, 0, 1]
        dx, dy = com[i, 1, 0], com[i, 1, 1]
        ddx, ddy = com[i, 2, 0], com[i, 2, 1]
        r2 = y * y + z * z
        s = math.sqrt(r2)
        ds = y * dy / s
        dds = (dy * dy + y * ddy) / s - (y * dy) ** 2 / (s * r2)
        u = x / s
        du = dx / s - x * ds / r2
        ddu = ddx / s - 2.0 * dx * ds / r2 - x * dds / r2 + 2.0 * x * ds * ds / (r2 * s)
        w = 1.0 + u * u
        traj[i, 0] = math.atan(u)
        traj[i, 1] = math.atan2(y, z)
        traj[i, 2] = du / w
        traj[i, 3] = z * dy / r2
        traj[i, 4] = ddu / w - 2.0 * u * du * du / (w * w)
        traj[i, 5] = z * ddy / r2 - 2.0 * z * y * dy * dy / (r2 * r2)
    return traj, com
