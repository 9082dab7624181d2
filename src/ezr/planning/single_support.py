"""Single-support phases: Runge-Kutta integration and the boundary-value solver.

A phase is set up either as in the paper, from explicit θ0, φ0, θ̇0, φ̇0
(:func:`integrate_single_support`), or by the gait designer (:func:`solve_single_support`),
which fixes the CoM positions at both ends of the phase and finds θ̇0, φ̇0 by shooting,
starting from the linear-inverted-pendulum velocities.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ezr.errors import ConvergenceError
from ezr.params import Config
from ezr.planning import dynamics
from ezr.planning.height import stance_height
from ezr.planning.lipm_single import lipm_phase
from ezr.planning.shooting import NOT_CONVERGED, SINGULAR, shoot

if TYPE_CHECKING:
    from ezr.planning.footsteps import StepDesign

__all__ = ["SingleSupport", "integrate_single_support", "single_meta", "solve_single_support"]

#: Finite-difference step of the shooting Jacobian [rad/s].
_FD_STEP = 1e-7


@dataclass(frozen=True)
class SingleSupport:
    """One integrated single-support phase, sampled every ``dt`` including both ends.

    Attributes:
        spherical: (n+1, 6) samples of (θ, φ, θ̇, φ̇, θ̈, φ̈) [rad, rad/s, rad/s²].
        com_support: (n+1, 3, 3) CoM position, velocity and acceleration (axis 1) in the
            support-foot frame [m, m/s, m/s²], the height's column included.
        iamr: (n+1, 3) IAMR (L̇x, L̇y, L̇z) about the CoM used by the ZMP equations [N·m].
        com_init_support: (3,) (x0, y0, z0) of the inertia update [m].
        zmp_support: (2,) the ZMP reference in the support-foot frame [m]: constant, or the
            middle of a moving one.
        iterations: shooting iterations (function evaluations); 0 for explicit initial values.
        correction: (2,) the solved initial rates less the guess's [rad/s]: a warm start
            for a like phase (:func:`solve_single_support`'s ``correction``).
        zmp_travel_support: (2,) the ZMP's travel through the phase, heel to toe [m]
            (zero: constant).
    """

    spherical: NDArray[np.float64]
    com_support: NDArray[np.float64]
    iamr: NDArray[np.float64]
    com_init_support: NDArray[np.float64]
    zmp_support: NDArray[np.float64]
    iterations: int
    correction: NDArray[np.float64] = field(default_factory=lambda: np.zeros(2))
    zmp_travel_support: NDArray[np.float64] = field(default_factory=lambda: np.zeros(2))


def _params(config: Config, com_init: ArrayLike, zmp: ArrayLike) -> NDArray[np.float64]:
    return dynamics.pack_params(
        com_height=config.robot.com_height_m,
        com_init=com_init,
        mass=config.robot.mass_kg,
        gravity=config.planner.gravity_mps2,
        inertia_init=config.robot.inertia,
        zmp=zmp,
        iamr_mode=config.planner.iamr_mode,
    )


def _height(config: Config, n: int) -> NDArray[np.float64] | None:
    """The phase's CoM height at every half step, None if constant (:mod:`ezr.planning.height`)."""
    dt = config.planner.dt_s
    config.gait.check_rise(n * dt, config.planner.gravity_mps2)
    return stance_height(config.gait, config.robot.com_height_m, n * dt, dt, n)


def _zmp_series(
    zmp_support: ArrayLike, travel: ArrayLike | None, n: int
) -> NDArray[np.float64] | None:
    """A ZMP moving by ``travel`` through the phase, centred on ``zmp_support``.

    At every half step, (2n + 1, 2); None if it does not move.
    """
    if travel is None or not np.any(np.asarray(travel, dtype=float)):
        return None
    s = np.arange(2 * n + 1) / (2.0 * n) - 0.5
    series: NDArray[np.float64] = np.asarray(zmp_support, float) + s[:, None] * np.asarray(
        travel, float
    )
    return series


def _n_samples(config: Config, duration_s: float | None = None) -> int:
    duration = config.gait.single_support_s if duration_s is None else duration_s
    return round(duration / config.planner.dt_s)


def _finish(
    config: Config,
    state0: NDArray[np.float64],
    params: NDArray[np.float64],
    iterations: int,
    iamr_input: NDArray[np.float64],
    height: NDArray[np.float64] | None,
    zmp: NDArray[np.float64] | None,
    n: int,
    traj: NDArray[np.float64] | None = None,
) -> SingleSupport:
    # ``traj``: the samples from ``state0`` when the shooting kept them, else integrated.
    if traj is None:
        traj = dynamics.integrate(state0, params, config.planner.dt_s, n, iamr_input, height,
                                  zmp)  # fmt: skip
    z = config.robot.com_height_m
    heights = None if height is None else height[0::2]
    kin = dynamics.com_kinematics(traj, z, heights)
    n = traj.shape[0]
    com = np.zeros((n, 3, 3))
    com[:, 0, 0], com[:, 0, 1] = kin[:, 0], kin[:, 1]
    com[:, 1, 0], com[:, 1, 1] = kin[:, 2], kin[:, 3]
    com[:, 2, 0], com[:, 2, 1] = kin[:, 4], kin[:, 5]
    if heights is None:
        com[:, 0, 2] = z
    else:
        com[:, :, 2] = heights
    if not np.all(np.isfinite(traj)):
        raise ConvergenceError(
            "single support diverged: the 2x2 ZMP system became singular or the state "
            f"non-finite (initial state {state0.tolist()}); the gait is too extreme for "
            f"single_support_s={(n - 1) * config.planner.dt_s:g} and com_height_m="
            f"{config.robot.com_height_m:.4g}"
        )
    return SingleSupport(
        spherical=traj,
        com_support=com,
        iamr=dynamics.iamr(traj, params, iamr_input, height),
        com_init_support=params[1:4].copy(),
        zmp_support=params[12:14].copy(),
        iterations=iterations,
        zmp_travel_support=np.zeros(2) if zmp is None else zmp[-1] - zmp[0],
    )


def integrate_single_support(
    config: Config,
    initial: ArrayLike,
    zmp_support: ArrayLike,
    com_init_support: ArrayLike | None = None,
    iamr_input: ArrayLike | None = None,
    zmp_travel: ArrayLike | None = None,
) -> SingleSupport:
    """Integrate one single support from explicit initial values, as in the paper.

    Args:
        config: robot, gait (the phase lasts ``single_support_s``) and planner settings.
        initial: (θ0, φ0, θ̇0, φ̇0) [rad, rad, rad/s, rad/s].
        zmp_support: (2,) constant ZMP reference in the support-foot frame [m].
        com_init_support: (3,) (x0, y0, z0) of the inertia update [m]; by default the CoM
            position at θ0, φ0.
        iamr_input: (n+1, 2) IAMR input (L̇x, L̇y) about the CoM at the phase's samples,
            added to the mode's own IAMR [N·m] (see :func:`ezr.planning.dynamics.integrate`).
        zmp_travel: (2,) the ZMP's travel through the phase [m]: it moves at a constant
            rate from ``zmp_support − travel/2`` to ``zmp_support + travel/2`` (heel to
            toe); None or zero holds it at ``zmp_support``.
    """
    state0 = np.asarray(initial, dtype=float).reshape(4)
    if com_init_support is None:
        kin = dynamics.com_kinematics(np.r_[state0, 0.0, 0.0][None, :], config.robot.com_height_m)
        com_init_support = [kin[0, 0], kin[0, 1], config.robot.com_height_m]
    n = _n_samples(config)
    height = _height(config, n)
    params = _params(config, com_init_support, zmp_support)
    u = dynamics.input_series(iamr_input, n)
    zmp = _zmp_series(zmp_support, zmp_travel, n)
    return _finish(config, state0, params, 0, u[:, :2], height, zmp, n)


def _rates_of(
    th0: float, ph0: float, z: float, velocity: ArrayLike
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The spherical rates (θ̇, φ̇) of a CoM velocity (ẋ, ẏ) at (θ0, φ0), and d(ẋ, ẏ)/d(θ̇, φ̇).

    The rates are the shooting's initial guess, the derivative its LIPM Jacobian's.
    """
    jac = dynamics.com_kinematics(np.array([[th0, ph0, 1.0, 0.0, 0, 0], [th0, ph0, 0, 1, 0, 0]]), z)
    d_xy = np.column_stack([jac[0, 2:4], jac[1, 2:4]])  # d(x, y)/d(θ̇, φ̇)
    result: NDArray[np.float64] = np.linalg.solve(
        d_xy, np.asarray(velocity, dtype=float).reshape(2)
    )
    return result, d_xy


def _pendulum(
    config: Config,
    height: NDArray[np.float64] | None,
    zmp: NDArray[np.float64] | None,
    u: NDArray[np.float64],
) -> bool:
    """Whether the phase is the linear inverted pendulum.

    ``zero`` mode, a constant height and ZMP, no IAMR input.
    """
    return (config.planner.iamr_mode == "zero" and height is None and zmp is None
            and not np.any(u[:, :2]))  # fmt: skip


def _lipm(
    config: Config,
    start: NDArray[np.float64],
    end: NDArray[np.float64],
    zmp_support: ArrayLike,
    n: int,
    params: NDArray[np.float64],
    lipm_guess: NDArray[np.float64],
) -> SingleSupport:
    """The pendulum's phase in closed form (:mod:`ezr.planning.lipm_single`)."""
    z, g = config.robot.com_height_m, config.planner.gravity_mps2
    p = np.ascontiguousarray(zmp_support, dtype=np.float64).reshape(2)
    traj, com = lipm_phase(start, end, p, math.sqrt(g / z), config.planner.dt_s, n, z)
    return SingleSupport(
        spherical=traj,
        com_support=com,
        iamr=np.zeros((traj.shape[0], 3)),  # the pendulum's: no IAMR of its own, no input
        com_init_support=params[1:4].copy(),
        zmp_support=params[12:14].copy(),
        iterations=0,
        correction=traj[0, 2:4] - lipm_guess,
    )


def solve_single_support(
    config: Config,
    com_start: ArrayLike,
    com_end: ArrayLike,
    zmp_support: ArrayLike,
    velocity_guess: ArrayLike,
    iamr_input: ArrayLike | None = None,
    duration_s: float | None = None,
    correction: ArrayLike | None = None,
    zmp_travel: ArrayLike | None = None,
) -> SingleSupport:
    """Solve the two-point boundary-value problem of one single support by shooting.

    Newton-Raphson on the initial rates (:func:`ezr.planning.shooting.shoot`), from the
    rates of ``velocity_guess``; a ``zero`` phase at a constant height and ZMP with no
    IAMR input is the linear inverted pendulum's, solved in closed form instead
    (:mod:`ezr.planning.lipm_single`, ``iterations`` 0).

    Args:
        config: robot, gait and planner settings.
        com_start: (2,) CoM (x, y) at the start, support-foot frame [m].
        com_end: (2,) CoM (x, y) the phase must end at [m].
        zmp_support: (2,) constant ZMP reference in the support-foot frame [m].
        velocity_guess: (2,) CoM (ẋ, ẏ) at the start to begin the search from [m/s].
        iamr_input: (n+1, 2) IAMR input (L̇x, L̇y) about the CoM at the phase's samples,
            added to the mode's own IAMR [N·m]; the ``multibody`` mode's whole-robot L̇.
        duration_s: the phase's duration [s] (default: ``single_support_s``).
        correction: (2,) added to the guess's initial rates [rad/s]: a like phase's
            :attr:`SingleSupport.correction` (the walk's same-side step before), which
            starts the search near its end.
        zmp_travel: (2,) the ZMP's travel through the phase, as in
            :func:`integrate_single_support` [m].

    Raises:
        ConvergenceError: no initial velocity reaches ``com_end`` within
            ``shooting_tol_m``; the message gives the residual.
    """
    z = config.robot.com_height_m
    start = np.asarray(com_start, dtype=float).reshape(2)
    end = np.asarray(com_end, dtype=float).reshape(2)
    th0, ph0 = dynamics.cartesian_to_spherical(start[0], start[1], z)
    dt, n = config.planner.dt_s, _n_samples(config, duration_s)
    height = _height(config, n)
    zmp = _zmp_series(zmp_support, zmp_travel, n)
    params = dynamics.switched(_params(config, [start[0], start[1], z], zmp_support), height, zmp)
    u = dynamics.input_series(iamr_input, n, height, zmp)
    lipm_guess, d_xy = _rates_of(th0, ph0, z, velocity_guess)
    if _pendulum(config, height, zmp, u):  # the boundary-value problem solved exactly
        return _lipm(config, start, end, zmp_support, n, params, lipm_guess)
    guess = lipm_guess if correction is None else lipm_guess + np.asarray(correction, float)
    planner = config.planner
    # The LIPM's end position moves by sinh(ωT)/ω per unit of initial CoM velocity.
    omega = np.sqrt(planner.gravity_mps2 / z)
    lipm_jacobian = np.sinh(omega * n * dt) / omega * d_xy
    samples = np.empty((n + 1, 6))
    r0, r1, err, evaluations, outcome, kept = shoot(
        th0, ph0, guess, end, params, u, dt, n, planner.shooting_tol_m,
        planner.shooting_max_iter, _FD_STEP, lipm_jacobian, samples,
        dynamics.height_switch(params),
    )  # fmt: skip
    if outcome == SINGULAR:
        raise ConvergenceError(
            f"single-support shooting is singular (end position insensitive to the "
            f"initial velocity) after {evaluations} evaluations: single_support_s="
            f"{n * dt:g} with com_height_m="
            f"{config.robot.com_height_m:.4g} is too long or the gait too extreme"
        )
    if outcome == NOT_CONVERGED:
        raise ConvergenceError(
            f"single-support shooting did not converge: end-position residual {err:.3g} m "
            f"> shooting_tol_m={planner.shooting_tol_m} after {evaluations} "
            f"evaluations (start {start.tolist()}, end {end.tolist()}, "
            f"zmp {np.asarray(zmp_support).tolist()}); raise shooting_max_iter="
            f"{planner.shooting_max_iter} or shooting_tol_m, or shorten "
            f"single_support_s={n * dt:g}"
        )
    state0 = np.array([th0, ph0, r0, r1])
    ss = _finish(config, state0, params, evaluations, u[:, :2], height, zmp, n,
                 samples if kept else None)  # fmt: skip
    return replace(ss, correction=np.array([r0, r1]) - lipm_guess)


def single_meta(i0: int, m: int, dt: float, d: StepDesign, ss: SingleSupport) -> dict[str, Any]:
    """A single support's entry in the pattern's ``phases`` meta."""
    th0, ph0, dth0, dph0 = ss.spherical[0, :4]
    return {
        "kind": "single",
        "t_start": i0 * dt,
        "t_end": (i0 + m) * dt,
        "support": d.support,
        "sole_center": d.sole_world.tolist(),
        "sole_yaw": d.yaw,
        "zmp_support": d.zmp_support.tolist(),
        "com_init_support": ss.com_init_support.tolist(),
        "com_end_support": d.com_end_support.tolist(),
        "theta0": float(th0),
        "phi0": float(ph0),
        "dtheta0": float(dth0),
        "dphi0": float(dph0),
        "shooting_evaluations": ss.iterations,
    }
