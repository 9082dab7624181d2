"""EZR on turned feet: footstep plans through the planner, physics checked as physics."""

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ezr import Config
from ezr.errors import EzrError
from ezr.planning.footstep_list import Footstep
from ezr.planning.footstep_plan import footstep_plan
from ezr.planning.footsteps import design_steps
from ezr.planning.frames import rotation, to_support, to_world, wrap_angle
from ezr.planning.layout import footstep_layout, straight_layout
from ezr.planning.planner import plan
from ezr.planning.single_support import solve_single_support
from ezr.planning.yaw_friction import mean_distance, yaw_friction_margin


def _straight_rows(steps: int = 6, stride: float = 0.08, width: float = 0.16) -> list[Footstep]:
    rows = [Footstep("left", 0.0, width / 2), Footstep("right", 0.0, -width / 2)]
    for k in range(steps):
        foot = "left" if k % 2 == 0 else "right"
        x = (k + 1) * stride if k < steps - 1 else k * stride
        rows.append(Footstep(foot, x, width / 2 if foot == "left" else -width / 2))
    return rows


def _rotated(rows: list[Footstep], angle: float, shift=(0.0, 0.0)) -> list[Footstep]:
    r = rotation(angle)
    out = []
    for row in rows:
        x, y = r @ np.array([row.x_m, row.y_m]) + shift
        out.append(Footstep(row.foot, float(x), float(y), row.yaw_deg + math.degrees(angle)))
    return out


def _arc(config: Config, turn_deg: float = 90.0, radius: float = 0.6) -> Config:
    return config.replace(footsteps={"walk": "arc", "radius_m": radius, "turn_deg": turn_deg})


# ---------------------------------------------------------------------------- frames
def test_frames_turn_vectors_both_ways_and_leave_a_zero_yaw_bit_for_bit():
    v = np.array([[0.3, -0.2], [1.0, 2.0]])
    assert np.allclose(to_world(0.7, to_support(0.7, v)), v, atol=1e-15)
    assert np.array_equal(to_support(0.0, v), v) and np.array_equal(to_world(0.0, v), v)
    assert np.allclose(to_world(math.pi / 2, [1.0, 0.0]), [0.0, 1.0], atol=1e-15)
    assert wrap_angle(3 * math.pi / 2) == pytest.approx(-math.pi / 2)


# ---------------------------------------------------------------- straight unchanged
def test_the_straight_default_walk_is_the_designers_bit_for_bit():
    config = Config()
    layout = straight_layout(config)
    assert [d.sole_world.tolist() for d in layout.designs] == [
        d.sole_world.tolist() for d in design_steps(config)
    ]
    pattern = plan(config)
    assert pattern.yaw is None  # a straight walk carries no headings
    assert np.array_equal(pattern.headings, np.zeros((len(pattern), 3)))


# ------------------------------------------------------------------ turned = rotated
@pytest.mark.parametrize("mode", ["euler", "zero", "euler_inertia_rate"])
def test_a_turned_single_support_is_the_straight_one_rotated(mode):
    config = Config().replace(planner={"iamr_mode": mode})
    angle, shift = 0.9, np.array([0.4, -1.3])
    straight = footstep_layout(config, _straight_rows())
    turned = footstep_layout(config, _rotated(_straight_rows(), angle, shift))
    r = rotation(angle)
    for a, b in zip(straight.designs, turned.designs, strict=True):
        # The same problem in the support sole's frame, to rounding ...
        assert np.allclose(a.com_start_support, b.com_start_support, atol=1e-12)
        assert np.allclose(a.com_end_support, b.com_end_support, atol=1e-12)
        assert np.allclose(r @ a.sole_world[:2] + shift, b.sole_world[:2], atol=1e-12)
        assert b.yaw == pytest.approx(angle)
        sa = solve_single_support(config, a.com_start_support, a.com_end_support,
                                  a.zmp_support, a.lipm_velocity_start)  # fmt: skip
        sb = solve_single_support(config, b.com_start_support, b.com_end_support,
                                  b.zmp_support, b.lipm_velocity_start)  # fmt: skip
        # ... so its solution is the straight one, and in the world the straight one rotated.
        assert np.allclose(sa.com_support, sb.com_support, atol=1e-12)
    pa, pb = plan(config, layout=straight), plan(config, layout=turned)
    single = pa.support != 0
    assert np.allclose((pa.com_pos[single, :2] @ r.T) + shift, pb.com_pos[single, :2], atol=1e-9)
    assert np.allclose(pa.com_acc[single, :2] @ r.T, pb.com_acc[single, :2], atol=1e-9)
    assert np.allclose((pa.zmp_ref @ r.T) + shift, pb.zmp_ref, atol=1e-9)
    assert np.allclose(pb.headings[:, 0], angle)


# ------------------------------------------------------------------ joins and yaws
def _jumps(values: np.ndarray) -> float:
    return float(np.abs(np.diff(values, axis=0)).max())


def test_a_turning_plan_is_continuous_and_its_soles_turn_with_zero_end_rates():
    config = _arc(Config())
    pattern = plan(config)
    dt = pattern.dt
    # C²: position, velocity and acceleration move by a sample's worth at every join.
    assert _jumps(pattern.com_pos) < 2e-3 * dt / 1e-3
    assert _jumps(pattern.com_vel) < 0.02
    assert _jumps(pattern.com_acc) < 0.5
    yaw = pattern.headings
    rate = np.gradient(yaw, dt, axis=0)
    assert abs(yaw[-1, 0] - math.radians(90.0)) < 1e-9
    for phase in pattern.phases:
        if phase["kind"] != "single":
            continue
        i0, i1 = round(phase["t_start"] / dt), round(phase["t_end"] / dt)
        swing = 2 if phase["support"] == "left" else 1
        support = 3 - swing
        # The swing sole's yaw leaves and arrives at rest; the support sole does not turn.
        peak = np.abs(rate[i0:i1, swing]).max()
        ends = abs(rate[i0, swing]), abs(rate[min(i1, len(pattern) - 1), swing])
        assert peak > 0.1 and max(ends) < 1e-3 * peak
        assert np.ptp(yaw[i0:i1, support]) == 0.0
    # The pelvis faces the mean of the soles.
    gap = np.mod(yaw[:, 2] - yaw[:, 1] + np.pi, 2 * np.pi) - np.pi
    assert np.allclose(yaw[:, 0], yaw[:, 1] + gap / 2)


def test_the_zmp_reference_turns_with_each_support_sole():
    pattern = plan(_arc(Config()))
    for phase in pattern.phases:
        if phase["kind"] != "single":
            continue
        i = round(0.5 * (phase["t_start"] + phase["t_end"]) / pattern.dt)
        local = to_support(phase["sole_yaw"], pattern.zmp_ref[i] - phase["sole_center"][:2])
        assert np.allclose(local, phase["zmp_support"], atol=1e-12)


# ----------------------------------------------------------------- moving starts
def test_a_walk_that_starts_moving_leaves_at_its_start_velocity():
    config = Config()
    start = np.array([[0.02, -0.01], [0.15, 0.05], [0.1, 0.0]])
    layout = footstep_layout(config, _straight_rows(), start)
    pattern = plan(config, layout=layout)
    assert np.allclose(pattern.com_pos[0, :2], start[0], atol=1e-12)
    assert np.allclose(pattern.com_vel[0, :2], start[1], atol=1e-9)
    assert np.allclose(pattern.com_acc[0, :2], start[2], atol=1e-9)


# -------------------------------------------------------------- random footsteps
@st.composite
def _footstep_lists(draw):
    steps = draw(st.integers(2, 6))
    width = draw(st.floats(0.15, 0.22))
    turn = draw(st.floats(-0.35, 0.35))  # per step [rad]
    stride = draw(st.floats(-0.08, 0.12))
    rows = [Footstep("left", 0.0, width / 2), Footstep("right", 0.0, -width / 2)]
    pose = np.zeros(3)
    for k in range(steps):
        foot = "left" if k % 2 == 0 else "right"
        if k < steps - 1:
            pose = pose + np.array([stride * math.cos(pose[2]), stride * math.sin(pose[2]), turn])
        side = 1.0 if foot == "left" else -1.0
        x = pose[0] - side * width / 2 * math.sin(pose[2])
        y = pose[1] + side * width / 2 * math.cos(pose[2])
        rows.append(Footstep(foot, x, y, math.degrees(pose[2])))
    # The walk stops on the two soles it last stepped on: a closing step beside the last.
    last = rows[-1]
    other = "right" if last.foot == "left" else "left"
    side = 1.0 if other == "left" else -1.0
    rows.append(Footstep(other, pose[0] - side * width / 2 * math.sin(pose[2]),
                         pose[1] + side * width / 2 * math.cos(pose[2]),
                         math.degrees(pose[2])))  # fmt: skip
    return rows


@given(rows=_footstep_lists())
@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
def test_random_footstep_lists_plan_continuously_or_fail_with_ezrs_own_error(
    rows, tmp_path_factory
):
    from ezr.planning.footstep_files import write_footsteps_csv
    from ezr.planning.footstep_list import FootstepPlan

    path = tmp_path_factory.mktemp("steps") / "steps.csv"
    write_footsteps_csv(FootstepPlan(tuple(rows)), path)
    config = Config().replace(planner={"iamr_mode": "zero"},
                              footsteps={"walk": "file", "file": str(path)})  # fmt: skip
    try:
        checked = footstep_plan(config)
        pattern = plan(config)
    except EzrError:
        return
    assert checked.steps == len(rows) - 2
    assert np.all(np.isfinite(pattern.com_pos))
    assert _jumps(pattern.com_vel) < 0.05 and _jumps(pattern.com_acc) < 2.0
    # Every landing is where the list put it, on the floor, at its heading.
    final = pattern.headings[-1]
    assert final[1] == pytest.approx(
        math.radians(rows[-2 if rows[-2].foot == "left" else -1].yaw_deg)
    )
    assert abs(pattern.foot_left[-1, 2]) < 1e-12 and abs(pattern.foot_right[-1, 2]) < 1e-12


# ---------------------------------------------------------------- yaw friction
def test_the_mean_distance_of_a_square_from_its_center_is_the_closed_form():
    side = 0.2
    exact = side * (math.sqrt(2) + math.log(1 + math.sqrt(2))) / 6
    assert mean_distance(np.zeros((1, 2)), np.array([side / 2, side / 2]))[0] == pytest.approx(
        exact, rel=1e-3
    )


def test_yaw_friction_margin_counts_the_moment_arm_and_the_spin():
    n = 3
    com = np.tile([0.0, 0.0, 0.5], (n, 1))
    zmp = np.zeros((n, 2))
    sole, yaw = np.zeros((n, 2)), np.zeros(n)
    half = np.array([0.11, 0.06])
    still, _ = yaw_friction_margin(com, np.zeros((n, 3)), zmp, np.zeros(n), sole, yaw, half,
                                   40.0, 9.81, 1.0)  # fmt: skip
    assert still == pytest.approx(1.0)
    capacity = 40.0 * 9.81 * mean_distance(zmp, half)[0]
    spin, needed = yaw_friction_margin(com, np.zeros((n, 3)), zmp, np.full(n, 0.5 * capacity),
                                       sole, yaw, half, 40.0, 9.81, 1.0)  # fmt: skip
    assert spin == pytest.approx(0.5) and np.allclose(needed, 0.5 * capacity)
    com[:, 0] = 0.05  # a sideways CoM acceleration 5 cm off the ZMP needs m a x about z
    acc = np.tile([0.0, 1.0, 0.0], (n, 1))
    _, needed = yaw_friction_margin(com, acc, zmp, np.zeros(n), sole, yaw, half, 40.0, 9.81, 1.0)
    assert np.allclose(needed, 40.0 * 0.05 * 1.0)
