"""The ``zero`` mode's closed-form single support: the pendulum's equation and ends, the
spherical coordinates it reports, and the RK4 integration it replaces."""

import numpy as np
import pytest

from ezr import Config
from ezr.planning import dynamics
from ezr.planning.lipm_single import lipm_phase
from ezr.planning.single_support import integrate_single_support, solve_single_support

Z, G, DT, N = 0.56, 9.81, 0.001, 400
OMEGA = np.sqrt(G / Z)
START, END, ZMP = np.array([-0.05, 0.04]), np.array([0.06, 0.035]), np.array([0.01, 0.06])


def test_the_closed_form_is_the_pendulum_between_its_ends():
    _, com = lipm_phase(START, END, ZMP, OMEGA, DT, N, Z)
    assert com[0, 0, :2] == pytest.approx(START, abs=1e-15)
    assert com[-1, 0, :2] == pytest.approx(END, abs=1e-14)
    assert np.all(com[:, 0, 2] == Z)
    # c̈ = ω² (c − p), and the velocity and acceleration are the position's derivatives (to
    # the central difference's error, dt² ω² / 6 of the next derivative).
    assert com[:, 2, :2] == pytest.approx(OMEGA**2 * (com[:, 0, :2] - ZMP), abs=1e-13)
    assert np.gradient(com[:, 0, :2], DT, axis=0)[1:-1] == pytest.approx(com[1:-1, 1, :2], abs=5e-6)
    assert np.gradient(com[:, 1, :2], DT, axis=0)[1:-1] == pytest.approx(com[1:-1, 2, :2], abs=3e-5)


def test_its_spherical_samples_give_back_the_cartesian_motion():
    traj, com = lipm_phase(START, END, ZMP, OMEGA, DT, N, Z)
    kin = dynamics.com_kinematics(traj, Z)
    for j in range(3):
        assert kin[:, 2 * j : 2 * j + 2] == pytest.approx(com[:, j, :2], abs=1e-13)
    assert dynamics.cartesian_to_spherical(START[0], START[1], Z) == pytest.approx(
        tuple(traj[0, :2]), abs=1e-15
    )


def test_a_zero_phase_is_the_rk4_integration_from_its_initial_rates():
    config = Config().replace(planner={"iamr_mode": "zero"}, robot={"com_height_m": Z})
    exact = solve_single_support(config, START, END, ZMP, velocity_guess=[0.3, -0.1])
    assert exact.iterations == 0  # no shooting
    rk4 = integrate_single_support(config, exact.spherical[0, :4], ZMP,
                                   com_init_support=exact.com_init_support)  # fmt: skip
    assert rk4.com_support[:, 0, :2] == pytest.approx(exact.com_support[:, 0, :2], abs=1e-9)
    assert rk4.com_support[:, 1, :2] == pytest.approx(exact.com_support[:, 1, :2], abs=1e-8)
    assert rk4.spherical == pytest.approx(exact.spherical, abs=1e-8)
    assert np.all(exact.iamr == 0.0)


def test_a_moving_zmp_or_an_iamr_input_keeps_the_shooting():
    config = Config().replace(planner={"iamr_mode": "zero"}, robot={"com_height_m": Z})
    moving = solve_single_support(config, START, END, ZMP, [0.3, -0.1], zmp_travel=[0.02, 0])
    pushed = solve_single_support(config, START, END, ZMP, [0.3, -0.1],
                                  iamr_input=np.full((N + 1, 2), 0.5))  # fmt: skip
    assert moving.iterations > 0 and pushed.iterations > 0
