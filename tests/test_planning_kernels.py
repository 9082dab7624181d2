"""The planner's compiled kernels: sampling against numpy and finite differences, shooting
against its tolerance, and a warm start that changes the work, not the answer."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ezr.errors import ConvergenceError
from ezr.params import Config
from ezr.planning.planner import plan
from ezr.planning.sampling import poly_samples, smoothstep_samples, swing_samples
from ezr.planning.single_support import solve_single_support

coefficients = st.lists(st.floats(-10, 10), min_size=1, max_size=10)


@settings(max_examples=50, deadline=None)
@given(coefficients)
def test_polynomial_samples_are_numpys_value_and_derivatives(coef):
    c = np.array(coef)
    tau = np.linspace(0.0, 0.7, 31)
    got = poly_samples(c, tau)
    P = np.polynomial.polynomial
    for order in range(3):
        want = P.polyval(tau, P.polyder(c, order)) if c.size > order else np.zeros_like(tau)
        np.testing.assert_allclose(got[:, order], want, rtol=1e-12, atol=1e-12)


def _fd(values, h):
    """Central differences of samples spaced ``h`` apart (interior points)."""
    return (values[2:] - values[:-2]) / (2 * h)


def test_smoothstep_derivatives_are_its_finite_differences():
    h = 1e-5
    u = np.arange(0.0, 1.0 + h / 2, h)
    s = smoothstep_samples(u)
    np.testing.assert_allclose(_fd(s[0], h), s[1, 1:-1], atol=1e-8)
    np.testing.assert_allclose(_fd(s[1], h), s[2, 1:-1], atol=1e-6)
    np.testing.assert_allclose(s[:, [0, -1]], [[0, 1], [0, 0], [0, 0]], atol=1e-15)


@pytest.mark.parametrize("rise", [0.2, 0.5])
def test_swing_samples_derivatives_are_finite_differences_and_land_on_the_footholds(rise):
    start, end = np.array([0.0, 0.1, 0.0]), np.array([0.16, 0.08, 0.01])
    h, duration = 1e-5, 0.4
    tau = np.arange(0.0, duration + h / 2, h)
    out = swing_samples(start, end, 0.04, duration, tau, rise)
    np.testing.assert_allclose(_fd(out[:, 0], h), out[1:-1, 1], atol=1e-6)
    # The smoothstep's jerk is not zero at its ends: where the lift's rise ends and its
    # descent begins the acceleration has a kink, which differences average across.
    s = tau[1:-1] / duration
    smooth = np.min(np.abs(s[:, None] - [rise, 1.0 - rise]), axis=1) > 2 * h / duration
    np.testing.assert_allclose(_fd(out[:, 1], h)[smooth], out[1:-1, 2][smooth], atol=1e-4)
    np.testing.assert_allclose(out[0], [start, np.zeros(3), np.zeros(3)], atol=1e-15)
    np.testing.assert_allclose(out[-1], [end, np.zeros(3), np.zeros(3)], atol=1e-15)
    mid = out[len(tau) // 2, 0]
    assert mid[2] == pytest.approx(0.5 * (start[2] + end[2]) + 0.04, abs=1e-12)


def _solve(config, correction=None):
    return solve_single_support(
        config, [-0.04, 0.07], [0.05, 0.06], [0.0, 0.0], [0.3, -0.1], correction=correction
    )


@pytest.mark.parametrize("mode", ["euler", "euler_inertia_rate"])
def test_shooting_meets_its_tolerance_and_a_warm_start_changes_only_the_work(mode):
    config = Config().replace(planner={"iamr_mode": mode})
    cold = _solve(config)
    end = cold.com_support[-1, 0, :2]
    np.testing.assert_allclose(end, [0.05, 0.06], atol=config.planner.shooting_tol_m)
    warm = _solve(config, correction=cold.correction)
    assert warm.iterations == 1  # started at the solution
    np.testing.assert_allclose(warm.com_support, cold.com_support, atol=1e-9)
    off = _solve(config, correction=cold.correction + np.array([0.05, -0.05]))  # poor start
    np.testing.assert_allclose(off.com_support, cold.com_support, atol=1e-9)


@pytest.mark.parametrize(
    ("start", "jacobian"), [("warm", "lipm"), ("poor", "lipm"), ("poor", "differenced")]
)
def test_the_shooting_keeps_the_trajectory_of_the_rates_it_returns(start, jacobian):
    """The samples the shooting keeps are, bit for bit, an integration from its answer."""
    from ezr.planning import dynamics
    from ezr.planning.dynamics_kernel import _rk4
    from ezr.planning.shooting import CONVERGED, shoot
    from ezr.planning.single_support import _params, _rates_of

    config = Config().replace(planner={"iamr_mode": "euler"})
    z, n, dt = config.robot.com_height_m, 400, config.planner.dt_s
    th0, ph0 = dynamics.cartesian_to_spherical(-0.04, 0.07, z)
    params = dynamics.switched(_params(config, [-0.04, 0.07, z], [0.0, 0.0]), None, None)
    u = dynamics.input_series(None, n, None, None)
    guess, d_xy = _rates_of(th0, ph0, z, [0.3, -0.1])
    if start == "poor":
        guess = guess + np.array([0.2, -0.2])
    omega = np.sqrt(config.planner.gravity_mps2 / z)
    jac0 = np.sinh(omega * n * dt) / omega * d_xy if jacobian == "lipm" else np.full((2, 2), np.nan)
    kept_samples = np.full((n + 1, 6), np.nan)
    r0, r1, _, evaluations, outcome, kept = shoot(
        th0, ph0, guess, np.array([0.05, 0.06]), params, u, dt, n, 1e-6, 50, 1e-7, jac0,
        kept_samples, None,
    )  # fmt: skip
    assert outcome == CONVERGED and evaluations > 1
    fresh = _rk4(np.array([th0, ph0, r0, r1]), params, u, dt, n, None)
    assert kept  # every step here reduced the residual: the last candidate is the answer
    np.testing.assert_array_equal(kept_samples, fresh)


def test_a_zero_phase_needs_no_shooting_and_no_warm_start():
    config = Config().replace(planner={"iamr_mode": "zero"})
    cold = _solve(config)
    assert cold.iterations == 0  # the pendulum's closed form (ezr.planning.lipm_single)
    np.testing.assert_allclose(cold.com_support[-1, 0, :2], [0.05, 0.06], atol=1e-14)
    warm = _solve(config, correction=cold.correction + np.array([0.05, -0.05]))
    np.testing.assert_array_equal(warm.com_support, cold.com_support)


def test_a_steady_walk_solves_its_steady_steps_in_one_integration():
    pattern = plan(Config().replace(gait={"steps": 12}))
    evaluations = [p["shooting_evaluations"] for p in pattern.phases if p["kind"] == "single"]
    assert all(e == 1 for e in evaluations[3:-1]), evaluations
    assert max(evaluations) <= 8


def test_an_unreachable_end_is_a_convergence_error_naming_the_residual():
    config = Config().replace(planner={"shooting_max_iter": 1})
    with pytest.raises(ConvergenceError, match="did not converge: end-position residual"):
        solve_single_support(config, [-0.04, 0.07], [0.9, 0.06], [0.0, 0.0], [0.3, -0.1])


@pytest.mark.parametrize("n", [2, 3, 7, 3400])
def test_the_tridiagonal_solve_is_lapacks_to_the_bit(n):
    """Against scipy's solve_banded (LAPACK dgtsv): the LIPM's system, whose first row
    pivots, and random ones that interchange rows here and there."""
    from scipy.linalg import solve_banded

    from ezr.planning.sampling import tridiagonal_solve

    rng = np.random.default_rng(n)
    c = 0.3 / (9.81 * 1e-6)
    lipm = np.zeros((3, n))
    lipm[0, 2:], lipm[1, 1:-1], lipm[2, :-2] = -c, 1.0 + 2.0 * c, -c
    lipm[1, 0] = lipm[1, -1] = 1.0
    for bands in (lipm, rng.normal(size=(3, n)), rng.normal(size=(3, n))):
        rhs = rng.normal(size=(n, 3))
        mine = tridiagonal_solve(bands[2, :-1].copy(), bands[1].copy(), bands[0, 1:].copy(), rhs)
        np.testing.assert_array_equal(mine, solve_banded((1, 1), bands, rhs))
    with pytest.raises(ZeroDivisionError, match="singular"):
        tridiagonal_solve(np.zeros(n - 1), np.zeros(n), np.zeros(n - 1), np.ones((n, 1)))
