"""Single-support dynamics of Eulerian ZMP Resolution, compiled for speed.

The CoM is described in spherical coordinates (θ, φ) about the support foot's sole
center at a constant height ``z`` (paper (3)-(5)), or at a height ``z(t)`` given with its
rates (:mod:`ezr.planning.height`). Given the ZMP reference (constant, or moving through
the phase), the ZMP equations (13) with the IAMR from Euler's equations are linear in θ̈ and φ̈; the
coefficients come from the sympy derivation in :mod:`ezr.planning.derivation`, generated into
``_generated.py``. Its kernels (:mod:`ezr.planning.dynamics_kernel`) compile those
functions with numba (when it is installed; otherwise they run as plain Python) and
integrate them with a fixed-step 4th-order Runge-Kutta scheme whose every stage uses the
inertia at that stage's state.

Why numba: the per-sample work is about a hundred scalar operations, so the cost is all
interpreter overhead; compiling the generated scalar code keeps it readable, leaves the
sympy output as the single source of truth, and runs a 1 ms sample in well under a
microsecond. Compiled functions are cached on disk after the first run.

State vectors are ``(θ, φ, θ̇, φ̇)`` [rad, rad, rad/s, rad/s]. The parameter vector
``params`` is packed by :func:`pack_params` in the order of
:data:`ezr.planning.derivation.PARAMETER_NAMES`. An IAMR *input* (L̇x, L̇y), a time series given
from outside (the whole robot's centroidal angular momentum rate in the ``multibody``
mode), is added to the mode's own IAMR; the RK4 stages between samples use its cubic
interpolation. A variable height is given at every half step, so each RK4 stage has its
exact ``(z, ż, z̈)``; it switches to the generated ``_vh`` functions, while a constant
height runs the constant-height ones (the paper's walk bit for bit).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ezr.params import IamrMode
from ezr.planning.dynamics_kernel import (
    _DDZ,
    _DZ,
    _H,
    _H_MID,
    _IN_X,
    _IN_Y,
    _INPUT_COLUMNS,
    _MOVING,
    _VARIABLE,
    _ZMP,
    _ZMP_MID,
    _accel,
    _iamr_many,
    _kinematics_many,
    _rk4,
)

__all__ = [
    "IAMR_WEIGHTS",
    "accelerations",
    "cartesian_to_spherical",
    "com_kinematics",
    "iamr",
    "input_series",
    "integrate",
    "pack_params",
    "switched",
]

#: Weights (w_euler, w_rate) of the one-body IAMR terms for each mode; ``multibody``
#: has none of its own: its IAMR is the input, the whole robot's centroidal L̇.
IAMR_WEIGHTS: dict[str, tuple[float, float]] = {
    "euler": (1.0, 0.0),
    "euler_inertia_rate": (1.0, 1.0),
    "zero": (0.0, 0.0),
    "multibody": (0.0, 0.0),
}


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
        com_height: CoM height z above the sole [m]; with a variable height, the one at
            the start (each stage's comes with the input series, :func:`input_series`).
        com_init: (3,) CoM position (x0, y0, z0) at the start of the phase, support-foot
            frame [m]; the inertia update (11) is measured from it.
        mass: total mass m [kg].
        gravity: g [m/s²].
        inertia_init: (3, 3) inertia tensor about the CoM at the standing posture [kg·m²].
        zmp: (2,) ZMP reference in the support-foot frame [m]; with a moving ZMP, the
            one at the start.
        iamr_mode: one of ``euler``, ``euler_inertia_rate``, ``zero``, ``multibody``.

    Returns:
        (22,) parameter vector; the IAMR input and the height's rates (entries 16-19)
        are 0 here and set per RK4 stage from the input series; the last two entries
        switch on a variable height and a moving ZMP (:func:`switched`).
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
            0.0,
            0.0,
            0.0,
            0.0,
        ]
    )


def input_series(
    iamr_input: ArrayLike | None,
    n: int,
    height: ArrayLike | None = None,
    zmp: ArrayLike | None = None,
) -> NDArray[np.float64]:
    """The inputs of ``n`` RK4 steps, (n + 1, 12).

    Each row: the IAMR input (L̇x, L̇y) (zeros when omitted), a variable height's
    (z, ż, z̈) and a moving ZMP's (X, Y) at the sample and at the half step after it
    (zeros where not given).

    Args:
        iamr_input: (n + 1, 2) IAMR input at the samples [N·m], or None.
        n: the steps.
        height: (2n + 1, 3) (z, ż, z̈) at every half step [m, m/s, m/s²]
            (:func:`ezr.planning.height.stance_height`), or None for a constant height.
        zmp: (2n + 1, 2) the ZMP reference (X, Y) at every half step, support-foot frame
            [m], or None for the parameters' constant one.

    Raises:
        ValueError: an input is not finite or not of its shape.
    """
    u = np.zeros((n + 1, _INPUT_COLUMNS))
    if iamr_input is not None:
        given = np.asarray(iamr_input, dtype=float)
        if given.shape != (n + 1, 2) or not np.all(np.isfinite(given)):
            raise ValueError(f"iamr_input must be finite of shape ({n + 1}, 2): got {given.shape}")
        u[:, :2] = given
    for series, columns, mid, name in (
        (height, _H, _H_MID, "height"),
        (zmp, _ZMP, _ZMP_MID, "zmp"),
    ):
        if series is None:
            continue
        s = np.asarray(series, dtype=float)
        width = mid - columns
        if s.shape != (2 * n + 1, width) or not np.all(np.isfinite(s)):
            raise ValueError(
                f"{name} must be finite of shape ({2 * n + 1}, {width}): got {s.shape}"
            )
        u[:, columns:mid] = s[0::2]
        u[:n, mid : mid + width] = s[1::2]
    return u


def height_switch(params: NDArray[np.float64]) -> bool | None:
    """The compiled kernels' ``vh`` argument for ``params`` (:func:`switched`'s).

    None at a constant height, True at a variable one: a walk at constant height never
    compiles the variable height's kernels (0.9 s of a first run after an install).
    """
    return None if params[_VARIABLE] == 0.0 else True


def switched(
    params: NDArray[np.float64], height: ArrayLike | None = None, zmp: ArrayLike | None = None
) -> NDArray[np.float64]:
    """``params`` with the variable-height and moving-ZMP switches set as those are given."""
    p = params.copy()
    p[_VARIABLE] = 0.0 if height is None else 1.0
    p[_MOVING] = 0.0 if zmp is None else 1.0
    return p


def accelerations(
    state: ArrayLike,
    params: NDArray[np.float64],
    iamr_input: ArrayLike = (0.0, 0.0),
    height: ArrayLike | None = None,
) -> tuple[float, float]:
    """Solve the 2×2 ZMP system for (θ̈, φ̈) [rad/s²] at one state (θ, φ, θ̇, φ̇).

    Args:
        state: (4,) (θ, φ, θ̇, φ̇) [rad, rad/s].
        params: packed parameters (:func:`pack_params`), the ZMP reference included.
        iamr_input: (2,) IAMR input (L̇x, L̇y) about the CoM added to the mode's own [N·m].
        height: (3,) a variable height's (z, ż, z̈) here [m, m/s, m/s²]; None: the
            parameters' constant height.
    """
    th, ph, dth, dph = np.asarray(state, dtype=float).reshape(4)
    p = switched(params, height)
    p[_IN_X], p[_IN_Y] = np.asarray(iamr_input, dtype=float).reshape(2)
    if height is not None:
        p[0], p[_DZ], p[_DDZ] = np.asarray(height, dtype=float).reshape(3)
    return _accel(th, ph, dth, dph, p, height_switch(p))


def integrate(
    state0: ArrayLike,
    params: NDArray[np.float64],
    dt: float,
    n: int,
    iamr_input: ArrayLike | None = None,
    height: ArrayLike | None = None,
    zmp: ArrayLike | None = None,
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
        height: (2n + 1, 3) a variable CoM height's (z, ż, z̈) at every half step
            (:func:`input_series`); None holds the parameters' constant height.
        zmp: (2n + 1, 2) a moving ZMP reference at every half step (:func:`input_series`);
            None holds the parameters' constant one.

    Returns:
        (n + 1, 6) samples of (θ, φ, θ̇, φ̇, θ̈, φ̈), the first being ``state0``.
    """
    s0 = np.asarray(state0, dtype=float).reshape(4)
    u = input_series(iamr_input, int(n), height, zmp)
    p = switched(params, height, zmp)
    return _rk4(s0, p, u, float(dt), int(n), height_switch(p))


def com_kinematics(
    traj: NDArray[np.float64], com_height: float, height: ArrayLike | None = None
) -> NDArray[np.float64]:
    """CoM (x, y, ẋ, ẏ, ẍ, ÿ) in the support-foot frame for (θ, φ, θ̇, φ̇, θ̈, φ̈) samples.

    At the constant ``com_height`` [m], or at ``height``: (len(traj), 3) (z, ż, z̈) at the
    samples.
    """
    traj = np.ascontiguousarray(traj, dtype=float)
    if height is None:
        heights = np.array([[float(com_height), 0.0, 0.0]])
    else:
        heights = np.ascontiguousarray(height, dtype=float).reshape(traj.shape[0], 3)
    return _kinematics_many(traj, heights, None if height is None else True)


def iamr(
    traj: NDArray[np.float64],
    params: NDArray[np.float64],
    iamr_input: ArrayLike | None = None,
    height: ArrayLike | None = None,
) -> NDArray[np.float64]:
    """IAMR (L̇x, L̇y, L̇z) about the CoM [N·m] at (θ, φ, θ̇, φ̇, θ̈, φ̈) samples.

    The mode's own IAMR plus ``iamr_input`` ((len(traj), 2), zero when omitted), at the
    variable ``height`` ((2 len(traj) − 1, 3), as :func:`integrate`'s) or the parameters'
    constant one.
    """
    traj = np.ascontiguousarray(traj, dtype=float)
    u = input_series(iamr_input, traj.shape[0] - 1, height)
    p = switched(params, height)
    return _iamr_many(traj, p, u, height_switch(p))


def cartesian_to_spherical(x: float, y: float, com_height: float) -> tuple[float, float]:
    """(θ, φ) [rad] of the CoM at (x, y, com_height) in the support-foot frame."""
    phi = math.atan2(y, com_height)
    theta = math.atan2(x * math.cos(phi), com_height)
    return theta, phi
