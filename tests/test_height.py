"""A CoM height that varies along single support: the profile, the pendulum it gives, its limits."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from ezr import plan
from ezr.errors import ConfigError
from ezr.params import Config
from ezr.planning.height import bump, rise_limit, stance_height
from ezr.planning.single_support import integrate_single_support

RISING = {"com_height_profile": "stance_rise", "com_rise_m": 0.03}


def test_the_bump_peaks_at_one_and_joins_c2():
    s = np.linspace(0.0, 1.0, 20001)
    b, db, ddb = bump(s)
    assert b[10000] == pytest.approx(1.0) and b.max() == pytest.approx(1.0)
    np.testing.assert_allclose([b[0], db[0], ddb[0], b[-1], db[-1], ddb[-1]], 0.0, atol=1e-12)
    h = s[1] - s[0]
    np.testing.assert_allclose(np.gradient(b, h)[1:-1], db[1:-1], atol=1e-6)
    np.testing.assert_allclose(np.gradient(db, h)[1:-1], ddb[1:-1], atol=1e-5)
    assert ddb.min() == pytest.approx(-24.0) and ddb.max() == pytest.approx(19.2, abs=1e-6)


def test_the_stages_heights_are_the_profile_at_every_half_step():
    gait = Config().gait.__class__(**RISING)
    h = stance_height(gait, 0.55, 0.4, 0.001, 400)
    assert h.shape == (801, 3)
    tau = np.arange(801) * 0.0005
    np.testing.assert_allclose(h[:, 0], 0.55 + 0.03 * 64 * (tau / 0.4) ** 3 * (1 - tau / 0.4) ** 3)
    assert stance_height(Config().gait, 0.55, 0.4, 0.001, 400) is None


def test_zero_mode_is_the_variable_height_pendulum():
    # ẍ = (g + z̈)(x − p)/z with z(t) the bump, integrated independently in Cartesian
    # coordinates, against the spherical RK4 of the generated equations.
    cfg = Config().replace(gait=RISING, planner={"iamr_mode": "zero"})
    g, z0, rise, big_t = 9.81, cfg.robot.com_height_m, 0.03, cfg.gait.single_support_s
    zmp = np.array([0.045, 0.02])
    th0, ph0, dth0, dph0 = -0.12, 0.05, 0.6, -0.2
    ss = integrate_single_support(cfg, [th0, ph0, dth0, dph0], zmp)

    def height(t):
        s = t / big_t
        z = z0 + rise * 64 * s**3 * (1 - s) ** 3
        ddz = rise * 384 * s * (1 - s) * (1 - 5 * s + 5 * s * s) / big_t**2
        return z, ddz

    def rhs(t, q):
        z, ddz = height(t)
        x, y, dx, dy = q
        return [dx, dy, (g + ddz) * (x - zmp[0]) / z, (g + ddz) * (y - zmp[1]) / z]

    # (3)-(5) at the start, where ż = 0: x = z tanθ secφ, y = z tanφ and their rates.
    x0, y0 = z0 * np.tan(th0) / np.cos(ph0), z0 * np.tan(ph0)
    sec_ph = 1 / np.cos(ph0)
    dx0 = z0 * sec_ph * (dth0 / np.cos(th0) ** 2 + np.tan(th0) * np.tan(ph0) * dph0)
    dy0 = z0 * dph0 / np.cos(ph0) ** 2
    t = np.arange(ss.spherical.shape[0]) * cfg.planner.dt_s
    ref = solve_ivp(rhs, (0, t[-1]), [x0, y0, dx0, dy0], t_eval=t, rtol=1e-12, atol=1e-13)
    com = ss.com_support
    np.testing.assert_allclose(com[:, 0, 0], ref.y[0], atol=1e-8)
    np.testing.assert_allclose(com[:, 0, 1], ref.y[1], atol=1e-8)
    np.testing.assert_allclose(com[:, 1, 0], ref.y[2], atol=1e-7)
    np.testing.assert_allclose(com[:, 0, 2], [height(tt)[0] for tt in t], atol=1e-12)
    assert np.ptp(com[:, 0, 2]) == pytest.approx(rise)


def test_a_rise_of_zero_is_the_constant_height_walk(patterns):
    flat = plan(Config().replace(
        gait={"steps": 4, "com_height_profile": "stance_rise", "com_rise_m": 0.0}
    ))  # fmt: skip
    for name in ("com_pos", "com_vel", "com_acc", "zmp_ref", "iamr"):
        np.testing.assert_array_equal(getattr(flat, name), getattr(patterns["euler"], name))
    np.testing.assert_array_equal(flat.com_pos[:, 2], Config().robot.com_height_m)


def test_the_rising_walk_rises_in_single_support_only(rising_patterns):
    p = rising_patterns["euler"]
    z0 = p.config.robot.com_height_m
    double = p.support == 0
    np.testing.assert_array_equal(p.com_pos[double, 2], z0)
    np.testing.assert_array_equal(p.com_vel[double, 2], 0.0)
    for phase in (ph for ph in p.phases if ph["kind"] == "single"):
        mid = round((phase["t_start"] + phase["t_end"]) / 2 / p.dt)
        assert p.com_pos[mid, 2] == pytest.approx(z0 + 0.03)
    # The heights' rates are the derivatives of the heights.
    np.testing.assert_allclose(np.gradient(p.com_pos[:, 2], p.dt), p.com_vel[:, 2], atol=1e-4)


def test_the_whole_robots_zmp_follows_the_reference_with_a_rising_com():
    # Independent inverse dynamics (MuJoCo's) of the multibody plan, CoM rising 3 cm.
    from ezr.pipeline import plan_and_check

    cfg = Config().replace(gait={"steps": 3, **RISING}, planner={"iamr_mode": "multibody"})
    pattern, results = plan_and_check(cfg, ["multibody"])
    assert results["multibody"]["rms_x_m"] < 1e-4
    assert results["multibody"]["rms_y_m"] < 1e-4
    assert np.ptp(pattern.com_pos[:, 2]) == pytest.approx(0.03)


def test_a_rise_that_unloads_the_feet_is_refused_naming_the_limit():
    low, high = rise_limit(0.25, 9.81)
    assert (low, high) == pytest.approx((-9.81 * 0.25**2 / 38.4, 9.81 * 0.25**2 / 48))
    with pytest.raises(ConfigError, match=r"com_rise_m=0.02 over a single support of 0.25 s"):
        Config().replace(gait={**RISING, "com_rise_m": 0.02, "single_support_s": 0.25})
    with pytest.raises(ConfigError, match=r"com_height_profile='bouncy' is not valid"):
        Config().replace(gait={"com_height_profile": "bouncy"})
    with pytest.raises(ConfigError, match=r"com_rise_m=0.4 lifts the hips to"):
        Config().replace(gait={**RISING, "com_rise_m": 0.4, "single_support_s": 2.0})
