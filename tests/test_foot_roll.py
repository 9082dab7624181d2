"""Toe-off and heel strike: soles rolled about their edges, planned, solved and measured."""

from functools import cache

import mujoco
import numpy as np
import pytest

from ezr import robots
from ezr.params import Config
from ezr.pipeline import plan_and_check, plan_pattern, support_margin
from ezr.planning.foot_roll import EDGE_LIFT_M, contact_corners, rolled_sole
from ezr.planning.lipm_boundaries import zmp_ends, zmp_travels
from ezr.planning.planner import plan, walk_layout
from ezr.planning.support_polygon import sole_boxes
from ezr.robots.model import load_model
from ezr.robots.registry import get_robot
from ezr.sim.geometry import _foot_corners

#: A long stride that rolls: the ZMP path passes each trailing toe and leading heel.
ROLLING = {
    "steps": 4, "stride_m": 0.26, "single_support_s": 0.25, "double_support_s": 0.1,
    "swing_rise_s": 0.08, "zmp_x_m": 0.03, "zmp_travel_m": 0.1, "toe_off_deg": 20.0,
    "heel_strike_deg": 8.0,
}  # fmt: skip


@cache
def _rolling(mode: str = "euler"):
    return plan(Config().replace(gait=ROLLING, planner={"iamr_mode": mode}))


def _corners_z(pattern, side: int) -> np.ndarray:
    """(N, 2) heights of the toe and heel edges of a sole [m]."""
    half = pattern.config.robot.foot_length_m / 2
    z = (pattern.foot_left, pattern.foot_right)[side][:, 2]
    beta = pattern.pitches[:, side]
    return np.column_stack([z - half * np.sin(beta), z + half * np.sin(beta)])


def test_a_rolled_sole_keeps_its_edge_where_the_flat_one_had_it():
    flat, half = np.array([0.3, 0.1, 0.0]), 0.11
    for yaw in (0.0, 0.7):
        heading = np.array([np.cos(yaw), np.sin(yaw), 0.0])
        for beta in (0.3, -0.2):
            center = rolled_sole(flat, yaw, [beta], half)[0]
            tilt = np.array([np.cos(beta) * heading[0], np.cos(beta) * heading[1], -np.sin(beta)])
            edge = np.sign(beta) * half  # the toe (β > 0) or the heel (β < 0)
            np.testing.assert_allclose(center + edge * tilt, flat + edge * heading, atol=1e-15)


def test_the_walk_lifts_its_heels_lands_on_them_and_never_goes_through_the_floor():
    p = _rolling()
    assert np.degrees(p.pitches.max()) == pytest.approx(20.0)
    assert np.degrees(p.pitches.min()) == pytest.approx(-8.0)
    for side in (0, 1):
        assert _corners_z(p, side).min() > -1e-12
        # Smooth: no jump in pitch or position, nor in their rates, from sample to sample.
        feet = (p.foot_left, p.foot_right)[side]
        assert np.abs(np.diff(p.pitches[:, side], 2)).max() < 1e-3
        assert np.abs(np.diff(feet, 2, axis=0)).max() < 2e-4
    flat = plan(Config().replace(gait={**ROLLING, "toe_off_deg": 0.0, "heel_strike_deg": 0.0}))
    assert flat.pitch is None


def test_a_sole_on_an_edge_stands_where_the_zmp_path_lets_it():
    # A sole on its toe edge carries nothing behind it, one on its heel edge nothing ahead:
    # the heel lifts once the double support's ZMP path has passed the trailing toe, and
    # the landed sole is flat before that path passes its heel.
    cfg = Config().replace(gait=ROLLING)
    p, layout = _rolling(), walk_layout(cfg)
    arrive, leave = zmp_ends(layout.refs, zmp_travels(cfg, layout.designs))
    half, dt = cfg.robot.foot_length_m / 2, p.dt
    doubles = [ph for ph in p.phases if ph["kind"] == "double"]
    checked = 0
    for k, ph in enumerate(doubles[:-1]):
        i0, i1 = round(ph["t_start"] / dt), round(ph["t_end"] / dt)
        s = np.linspace(0.0, 1.0, i1 - i0, endpoint=False)
        blend = (10 * s**3 - 15 * s**4 + 6 * s**5)[:, None]
        path = leave[k] + blend * (arrive[k + 1] - leave[k])
        for side, feet in enumerate((p.foot_left, p.foot_right)):
            beta = p.pitches[i0:i1, side]
            on_edge = half * 2 * np.abs(np.sin(beta)) > EDGE_LIFT_M
            lifted = beta > 0
            x_edge = feet[i0, 0] + np.where(lifted, half, -half)
            ahead = path[:, 0] - x_edge
            assert np.all(ahead[on_edge & lifted] >= 0.0)
            assert np.all(ahead[on_edge & ~lifted] <= 0.0)
            checked += int(on_edge.any())
    assert checked >= 4


def test_the_whole_robots_zmp_follows_the_reference_on_rolling_feet():
    cfg = Config().replace(gait={**ROLLING, "steps": 3}, planner={"iamr_mode": "multibody"})
    pattern, results = plan_and_check(cfg, ["multibody"])
    # MuJoCo's inverse dynamics of the joint motion, rolled soles included: as close as the
    # same fast gait on flat feet (0.16 mm RMS in x, its swing leg's momentum large).
    assert pattern.pitches.max() > np.radians(19.0)
    assert results["multibody"]["rms_x_m"] < 3e-4
    assert results["multibody"]["rms_y_m"] < 1e-4


@pytest.mark.parametrize("robot", ["mari3", "g1", "talos"])
def test_fk_of_ik_puts_the_rolled_soles_where_planned(robot):
    # Positions exactly; orientations exactly for the generic leg IK; for MARI-3's
    # heuristic (17), hip pitch + knee + ankle pitch turns the sole about the axis the hip
    # roll tilts, so its normal is off the planned one by a fraction of a degree.
    base = Config() if robot == "mari3" else robots.config(robot)
    gait = {**ROLLING} if robot == "mari3" else {
        "steps": 4, "stride_m": 2 * base.gait.stride_m, "toe_off_deg": 20.0,
        "heel_strike_deg": 8.0,
    }  # fmt: skip
    p = plan_pattern(base.replace(gait=gait))
    model = load_model(robot=robot)
    data = mujoco.MjData(model)
    entry = get_robot(robot)
    sites = [model.site(entry.sole_sites[s]).id for s in ("left", "right")]
    qpos = np.hstack([p.base_pos, p.base_quat, p.q])
    worst_pos = worst_axis = 0.0
    for k in range(0, len(p), 7):
        data.qpos[:] = qpos[k]
        mujoco.mj_kinematics(model, data)
        for j, (site, feet) in enumerate(zip(sites, (p.foot_left, p.foot_right), strict=True)):
            worst_pos = max(worst_pos, np.abs(data.site_xpos[site] - feet[k]).max())
            b, yaw = p.pitches[k, j], p.headings[k, 1 + j]
            normal = np.array([np.sin(b) * np.cos(yaw), np.sin(b) * np.sin(yaw), np.cos(b)])
            cos = data.site_xmat[site].reshape(3, 3)[:, 2] @ normal
            worst_axis = max(worst_axis, float(np.degrees(np.arccos(min(cos, 1.0)))))
    assert p.pitches.max() == pytest.approx(np.radians(20.0))
    assert worst_pos < 1e-8
    assert worst_axis < (0.5 if robot == "mari3" else 1e-4)


def test_a_sole_on_its_toe_supports_on_its_toe_edge_only():
    half = np.array([0.11, 0.06])
    boxes = sole_boxes(np.zeros((3, 2)), np.zeros(3), half)
    edges = contact_corners(boxes, np.array([0.3, -0.3, 1e-4]), 0.22)
    np.testing.assert_allclose(edges[0, :, 0], 0.11)  # the toe edge
    np.testing.assert_allclose(edges[1, :, 0], -0.11)  # the heel edge
    np.testing.assert_array_equal(edges[2], boxes[2])  # a heel lifted 0.02 mm: flat
    # Measured: the part of a tilted box's bottom within EDGE_LIFT_M of its lowest corner.
    beta = 0.2
    rot = np.array([[np.cos(beta), 0, np.sin(beta)], [0, 1, 0], [-np.sin(beta), 0, np.cos(beta)]])
    size = np.array([0.11, 0.06, 0.01])
    corners = _foot_corners(np.zeros((1, 3)), rot.reshape(1, 9), size, edges=True)[0]
    strip = EDGE_LIFT_M / np.sin(beta) * np.cos(beta)  # its width along x
    toe_x = 0.11 * np.cos(beta) - 0.01 * np.sin(beta)  # the bottom face's toe edge
    assert corners[:, 0].max() == pytest.approx(toe_x)
    assert corners[:, 0].min() == pytest.approx(toe_x - strip)
    flat = _foot_corners(np.zeros((1, 3)), rot.reshape(1, 9), size)[0]
    assert np.ptp(flat[:, 0]) == pytest.approx(2 * 0.11 * np.cos(beta))


def test_the_planned_polygon_of_a_rolling_walk_uses_the_edges():
    p = _rolling("zero")
    margin = support_margin(p, p.zmp_ref)
    flat = support_margin(p.__class__(**{**p.__dict__, "pitch": None}), p.zmp_ref)
    rolled = (np.abs(p.pitches) > np.radians(1.0)).any(axis=1)
    assert np.all(margin[rolled] <= flat[rolled] + 1e-12)
    assert np.any(margin[rolled] < flat[rolled] - 1e-3)


@pytest.mark.slow
def test_a_fast_rolling_walk_walks_in_the_simulator():
    # 6 steps of the long rolling stride with the DCM stabilizer (ideal profile): the soles
    # roll as planned, none falls, the ZMP stays in the polygon of what touches the floor.
    from ezr.walk import simulate

    cfg = Config().replace(
        gait={**ROLLING, "steps": 6}, planner={"iamr_mode": "multibody"},
        stabilizer={"type": "dcm"},
    )  # fmt: skip
    result, _ = simulate(plan_pattern(cfg))
    metrics = result.metrics()
    assert not metrics["fell"]
    assert metrics["zmp_inside_support_ratio"] > 0.97
    assert metrics["airborne_s"] < 0.02


def test_the_fast_example_is_a_rolling_walk_that_plans():
    from pathlib import Path

    from ezr.config_file import load_config

    cfg = load_config(Path(__file__).resolve().parents[1] / "examples" / "fast.toml")
    assert cfg.gait.toe_off_deg > 0 and cfg.gait.heel_strike_deg > 0
    p = plan(cfg.replace(gait={"steps": 4}, planner={"iamr_mode": "euler"}))
    assert p.pitch is not None and p.pitches.max() == pytest.approx(np.radians(6.0))
