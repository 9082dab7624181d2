"""Single support: the generated trajectory satisfies the paper's ZMP equations."""

import numpy as np
import pytest

from ezr.errors import ConvergenceError
from ezr.params import IAMR_MODES
from ezr.planning.single_support import integrate_single_support, solve_single_support

ZERO_MODE_TOL_M = 1e-6
EULER_MODE_TOL_M = 1e-4


def _single_support_blocks(pattern):
    """(indices, phase) for every single-support phase of a pattern."""
    for phase in pattern.phases:
        if phase["kind"] != "single":
            continue
        idx = np.flatnonzero(
            (pattern.t >= phase["t_start"] - 1e-9) & (pattern.t < phase["t_end"] - 1e-9)
        )
        yield idx, phase


def test_zero_mode_point_mass_zmp_equals_reference(patterns):
    p = patterns["zero"]
    g, z = p.meta["gravity"], p.meta["com_height"]
    single = p.support != 0
    zmp = p.com_pos[:, :2] - z / g * p.com_acc[:, :2]
    assert np.max(np.abs(zmp[single] - p.zmp_ref[single])) < ZERO_MODE_TOL_M
    assert np.all(p.iamr[single] == 0.0)


def _independent_zmp(pattern, idx, phase):
    """ZMP of the paper's (1)-(2) with (3)-(5), (7)-(8), (12) and Euler's equations, in
    plain numpy, from the saved CoM positions only (derivatives by finite differences)."""
    meta = pattern.meta
    m, g, dt = meta["mass"], meta["gravity"], meta["dt"]
    j0 = np.array(meta["inertia_init"])
    x0, y0, z0 = phase["com_init_support"]
    sole = np.array(phase["sole_center"])
    pos = pattern.com_pos[idx] - sole
    x, y, z = pos[:, 0], pos[:, 1], pos[:, 2]  # the height as planned, constant or not
    phi = np.arctan2(y, z)
    theta = np.arctan2(x * np.cos(phi), z)
    d1 = lambda a: np.gradient(a, dt, edge_order=2)  # noqa: E731
    dth, dph = d1(theta), d1(phi)
    ddth, ddph = d1(dth), d1(dph)
    ddx, ddy, ddz = d1(d1(x)), d1(d1(y)), d1(d1(z))
    # (7), (8)
    w = np.stack([-dph, dth * np.cos(phi), -dth * np.sin(phi)], axis=1)
    dw = np.stack(
        [
            -ddph,
            ddth * np.cos(phi) - dth * dph * np.sin(phi),
            -ddth * np.sin(phi) - dth * dph * np.cos(phi),
        ],
        axis=1,
    )
    # (12), component form, with r = z secθ secφ
    r = z / (np.cos(theta) * np.cos(phi))
    rx, ry, rz = (
        r * np.sin(theta) - x0,
        r * np.cos(theta) * np.sin(phi) - y0,
        r * np.cos(theta) * np.cos(phi) - z0,
    )
    jj = np.empty((len(idx), 3, 3))
    jj[:, 0, 0] = j0[0, 0] + m * (ry**2 + rz**2)
    jj[:, 1, 1] = j0[1, 1] + m * (rz**2 + rx**2)
    jj[:, 2, 2] = j0[2, 2] + m * (rx**2 + ry**2)
    jj[:, 0, 1] = jj[:, 1, 0] = j0[0, 1] - m * rx * ry
    jj[:, 0, 2] = jj[:, 2, 0] = j0[0, 2] - m * rx * rz
    jj[:, 1, 2] = jj[:, 2, 1] = j0[1, 2] - m * ry * rz
    ldot = np.einsum("nij,nj->ni", jj, dw) + np.cross(w, np.einsum("nij,nj->ni", jj, w))
    if meta["iamr_mode"] == "euler_inertia_rate":
        djj = np.gradient(jj, dt, axis=0, edge_order=2)
        ldot += np.einsum("nij,nj->ni", djj, w)
    load = m * (g + ddz)  # (13) with z̈: the feet carry m (g + z̈)
    zmp_x = x - m * z * ddx / load - ldot[:, 1] / load
    zmp_y = y - m * z * ddy / load + ldot[:, 0] / load
    return np.stack([zmp_x, zmp_y], axis=1), ldot


@pytest.mark.parametrize("walk", ["paper", "stance_rise", "heel_to_toe"])
@pytest.mark.parametrize("mode", ["euler", "euler_inertia_rate"])
def test_eulerian_zmp_recomputed_independently_equals_reference(
    patterns, rising_patterns, heel_to_toe_patterns, mode, walk
):
    p = {"paper": patterns, "stance_rise": rising_patterns,
         "heel_to_toe": heel_to_toe_patterns}[walk][mode]  # fmt: skip
    if walk == "stance_rise":
        assert np.ptp(p.com_pos[:, 2]) == pytest.approx(0.03, abs=1e-9)
    checked = 0
    for idx, phase in _single_support_blocks(p):
        zmp, ldot = _independent_zmp(p, idx, phase)
        ref = p.zmp_ref[idx] - np.asarray(phase["sole_center"])[:2]  # moving or not
        inner = slice(2, -2)  # one-sided differences at the very ends are less accurate
        assert np.max(np.abs(zmp[inner] - ref[inner])) < EULER_MODE_TOL_M
        assert np.max(np.abs(ldot[inner, :2] - p.iamr[idx][inner])) < 1e-2
        checked += 1
    assert checked == p.meta["steps"]


def test_iamr_modes_differ(patterns):
    single = patterns["euler"].support != 0
    iamr = {m: patterns[m].iamr[single] for m in IAMR_MODES}
    assert np.abs(iamr["euler"]).max() > 0.1
    assert not np.allclose(iamr["euler"], iamr["euler_inertia_rate"])
    assert not np.allclose(patterns["euler"].com_pos, patterns["zero"].com_pos)


def test_explicit_initial_values_as_in_the_paper(default_config):
    ss = integrate_single_support(default_config, [0.0, 0.05, 0.4, -0.1], [0.045, 0.02])
    assert ss.spherical.shape == (401, 6)
    assert ss.iterations == 0
    np.testing.assert_allclose(ss.spherical[0, :4], [0.0, 0.05, 0.4, -0.1])
    z = default_config.robot.com_height_m
    np.testing.assert_allclose(ss.com_init_support, [0.0, z * np.tan(0.05), z])


def test_rk4_converges_at_fourth_order(default_config):
    ends = []
    for dt in (0.004, 0.002, 0.001):
        cfg = default_config.replace(planner={"dt_s": dt})
        ends.append(
            integrate_single_support(cfg, [0.0, 0.05, 0.4, -0.1], [0.045, 0.02]).spherical[-1, :2]
        )
    ratio = np.linalg.norm(ends[0] - ends[1]) / np.linalg.norm(ends[1] - ends[2])
    assert 12 < ratio < 20  # 2^4 = 16


def test_shooting_hits_the_end_target(default_config):
    ss = solve_single_support(
        default_config, [0.0, 0.06], [0.09, 0.06], [0.045, 0.02], [0.28, -0.12]
    )
    np.testing.assert_allclose(ss.com_support[-1, 0, :2], [0.09, 0.06], atol=1e-9)


def test_shooting_reports_the_residual_when_it_fails(default_config):
    cfg = default_config.replace(planner={"shooting_max_iter": 1})
    with pytest.raises(ConvergenceError, match=r"residual .* m > shooting_tol_m"):
        solve_single_support(cfg, [0.0, 0.06], [0.3, -0.2], [0.045, 0.02], [0.0, 0.0])
