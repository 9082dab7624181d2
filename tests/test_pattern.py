"""The whole walk: C² joins, swing feet, start and stop at rest, ZMP in the polygon."""

import numpy as np
import pytest

from ezr import plan
from ezr.params import IAMR_MODES
from ezr.pattern import Pattern
from ezr.planning.double_support import plan_double_support
from ezr.planning.swing import swing_trajectory

JOIN_TOL = 1e-9


def _join_indices(pattern):
    return [round(ph["t_start"] / pattern.dt) for ph in pattern.phases[1:]]


@pytest.mark.parametrize("walk", ["paper", "stance_rise", "heel_to_toe"])
@pytest.mark.parametrize("mode", IAMR_MODES)
def test_c2_continuity_at_every_join(patterns, rising_patterns, heel_to_toe_patterns, mode, walk):
    p = {"paper": patterns, "stance_rise": rising_patterns,
         "heel_to_toe": heel_to_toe_patterns}[walk][mode]  # fmt: skip
    dt = p.dt
    joins = _join_indices(p)
    assert len(joins) == 2 * p.meta["steps"]
    for i in joins:
        # Across a join the sampled signals behave as inside a phase: the one-step change
        # of each quantity matches its derivative, with no jump.
        for value, rate, bound in ((p.com_pos, p.com_vel, 1e-6), (p.com_vel, p.com_acc, 1e-3)):
            left = value[i] - value[i - 1]
            step = 0.5 * (rate[i] + rate[i - 1]) * dt
            assert np.max(np.abs(left - step)) < bound, (i, value[i], value[i - 1])
        # The acceleration is continuous: its change across the join is one step of the
        # jerk on either side, like the changes next to it, not a jump.
        jump = np.abs(p.com_acc[i] - p.com_acc[i - 1])
        beside = np.maximum(np.abs(p.com_acc[i + 1] - p.com_acc[i]),
                            np.abs(p.com_acc[i - 1] - p.com_acc[i - 2]))  # fmt: skip
        assert np.all(jump <= 1.5 * beside + 1e-9), (i, jump, beside)


def test_double_support_matches_both_ends_exactly():
    start = np.array([[0.1, -0.02], [0.3, -0.12], [0.5, 1.0]])
    end = np.array([[0.2, 0.02], [0.28, 0.12], [-0.4, -1.1]])
    for mid in (None, [0.15, 0.0]):
        ds = plan_double_support(start, end, 0.2, com_height=0.57, gravity=9.81, mid_zmp=mid)
        np.testing.assert_allclose(ds.evaluate([0.0])[0], start, atol=JOIN_TOL)
        np.testing.assert_allclose(ds.evaluate([0.2])[0], end, atol=JOIN_TOL)
        assert ds.polys[0].degree() == (5 if mid is None else 6)
    s = ds.evaluate([0.1])[0]
    np.testing.assert_allclose(s[0] - 0.57 / 9.81 * s[2], [0.15, 0.0], atol=JOIN_TOL)


def test_single_support_ends_join_the_double_support_polynomials(default_config):
    from ezr.planning.footsteps import design_steps
    from ezr.planning.planner import _world_state
    from ezr.planning.single_support import solve_single_support

    cfg = default_config.replace(gait={"steps": 3})
    p = plan(cfg)
    designs = design_steps(cfg)
    for d in designs:
        ss = solve_single_support(cfg, d.com_start_support, d.com_end_support, d.zmp_support,
                                  d.lipm_velocity_start)  # fmt: skip
        start = _world_state(d, ss, 0)
        i = round([ph for ph in p.phases if ph["kind"] == "single"][d.index]["t_start"] / p.dt)
        np.testing.assert_allclose(p.com_pos[i, :2], start[0], atol=JOIN_TOL)
        np.testing.assert_allclose(p.com_vel[i, :2], start[1], atol=JOIN_TOL)
        np.testing.assert_allclose(p.com_acc[i, :2], start[2], atol=JOIN_TOL)
        end = _world_state(d, ss, -1)
        j = i + round(cfg.gait.single_support_s / p.dt)  # first sample of the next phase
        np.testing.assert_allclose(p.com_pos[j, :2], end[0], atol=JOIN_TOL)
        np.testing.assert_allclose(p.com_vel[j, :2], end[1], atol=JOIN_TOL)
        np.testing.assert_allclose(p.com_acc[j, :2], end[2], atol=JOIN_TOL)


def test_swing_foot_boundary_conditions():
    tau = np.array([0.0, 0.2, 0.4])
    s = swing_trajectory([0.0, 0.08, 0.0], [0.3, 0.08, 0.0], 0.04, 0.4, tau)
    np.testing.assert_allclose(s[0, 0], [0.0, 0.08, 0.0], atol=1e-12)
    np.testing.assert_allclose(s[2, 0], [0.3, 0.08, 0.0], atol=1e-12)
    np.testing.assert_allclose(s[[0, 2], 1:], 0.0, atol=1e-12)  # velocity and acceleration
    np.testing.assert_allclose(s[1, 0], [0.15, 0.08, 0.04], atol=1e-12)
    fine = swing_trajectory(
        [0.0, 0.08, 0.0], [0.3, 0.08, 0.0], 0.04, 0.4, np.linspace(0, 0.4, 4001)
    )
    np.testing.assert_allclose(
        np.gradient(fine[:, 0], 1e-4, axis=0)[5:-5], fine[5:-5, 1], atol=1e-5
    )
    assert fine[:, 0, 2].min() >= 0.0 and fine[:, 0, 2].max() == pytest.approx(0.04)


def test_feet_flat_on_the_floor_except_the_swing_foot(patterns):
    p = patterns["euler"]
    for foot, swinging in ((p.foot_left, p.support == 2), (p.foot_right, p.support == 1)):
        assert np.all(foot[~swinging, 2] == 0.0)
        assert foot[swinging, 2].max() == pytest.approx(p.config.gait.foot_height_m, rel=1e-3)
        # A foot only moves while it swings.
        moving = np.any(np.abs(np.diff(foot, axis=0)) > 0, axis=1)
        assert np.all(swinging[1:][moving] | swinging[:-1][moving])


def test_starts_and_ends_standing_at_rest(patterns):
    for p in patterns.values():
        for i in (0, -1):
            np.testing.assert_allclose(p.com_vel[i], 0.0, atol=1e-12)
            np.testing.assert_allclose(p.com_acc[i], 0.0, atol=1e-12)
            mid = 0.5 * (p.foot_left[i] + p.foot_right[i])
            np.testing.assert_allclose(p.com_pos[i, :2], mid[:2], atol=1e-12)
            assert p.foot_left[i, 0] == p.foot_right[i, 0]


def _inside_rectangles_hull(point, centers, length, width):
    corners = np.array(
        [
            np.add(c[:2], [sx * length / 2, sy * width / 2])
            for c in centers
            for sx in (-1, 1)
            for sy in (-1, 1)
        ]
    )
    from scipy.spatial import ConvexHull

    hull = ConvexHull(corners)
    return np.all(hull.equations[:, :2] @ point + hull.equations[:, 2] <= 1e-12)


@pytest.mark.parametrize("order", [5, 6])
def test_point_mass_zmp_inside_support_polygon_in_double_support(default_config, order):
    cfg = default_config.replace(gait={"steps": 4, "double_support_order": order})
    p = plan(cfg)
    g, z = p.meta["gravity"], p.meta["com_height"]
    zmp = p.com_pos[:, :2] - z / g * p.com_acc[:, :2]
    double = np.flatnonzero(p.support == 0)
    np.testing.assert_allclose(zmp[double], p.zmp_ref[double], atol=1e-12)
    length, width = cfg.robot.foot_length_m, cfg.robot.foot_width_m
    assert double.size > 0
    for i in double:
        assert _inside_rectangles_hull(zmp[i], [p.foot_left[i], p.foot_right[i]], length, width), i


def test_zmp_reference_is_inward_in_single_support(patterns):
    p = patterns["euler"]
    left, right = p.support == 1, p.support == 2
    np.testing.assert_allclose(p.zmp_ref[left, 1] - p.foot_left[left, 1], -0.02)
    np.testing.assert_allclose(p.zmp_ref[right, 1] - p.foot_right[right, 1], 0.02)
    np.testing.assert_allclose(p.zmp_ref[left, 0] - p.foot_left[left, 0], 0.045)


def test_save_load_round_trip_and_determinism(tmp_path, default_config, patterns):
    p = patterns["euler"]
    path = p.save(tmp_path / "pattern.npz")
    back = Pattern.load(path)
    for name, value in p.arrays().items():
        np.testing.assert_array_equal(back.arrays()[name], value)
    assert back.meta == p.meta
    for key in (
        "version",
        "iamr_mode",
        "dt",
        "gravity",
        "mass",
        "com_height",
        "inertia_init",
        "phases",
    ):
        assert key in back.meta
    single = [ph for ph in back.phases if ph["kind"] == "single"]
    assert {"com_init_support", "theta0", "phi0", "dtheta0", "dphi0", "sole_center"} <= set(
        single[0]
    )
    again = plan(default_config.replace(gait={"steps": 4}))
    for name, value in p.arrays().items():
        np.testing.assert_array_equal(getattr(again, name), value)
    csv = p.save_csv(tmp_path / "pattern.csv")
    header = csv.read_text().splitlines()[0].split(",")
    assert header[:4] == ["t", "com_pos_x", "com_pos_y", "com_pos_z"]
    assert len(csv.read_text().splitlines()) == len(p) + 1


def test_the_same_pattern_saves_the_same_bytes_in_numpys_layout(tmp_path, patterns):
    import zipfile

    p = patterns["euler"]
    first = p.save(tmp_path / "a.npz").read_bytes()
    with zipfile.ZipFile(tmp_path / "a.npz") as archive:
        stamps = {info.date_time for info in archive.infolist()}
        names = set(archive.namelist())
    assert stamps == {(1980, 1, 1, 0, 0, 0)}  # no clock in the file
    assert names == {f"{name}.npy" for name in ("meta", *p.arrays())}
    assert p.save(tmp_path / "b.npz").read_bytes() == first
    with np.load(tmp_path / "b.npz", allow_pickle=False) as loaded:
        np.testing.assert_array_equal(loaded["com_pos"], p.com_pos)


def test_loading_a_missing_or_incomplete_file_is_an_ezr_error(tmp_path):
    from ezr.errors import EzrError

    with pytest.raises(EzrError, match="does not exist"):
        Pattern.load(tmp_path / "nope.npz")
    np.savez(tmp_path / "bad.npz", t=np.zeros(3))
    with pytest.raises(EzrError, match="lacks com_pos"):
        Pattern.load(tmp_path / "bad.npz")
