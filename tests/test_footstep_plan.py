"""Footstep plans: the straight walk as the designer lays it, the generators' geometry,
every step limit, the soles' distance against a brute-force one, and random plans."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import ezr.robots as robots
from ezr.config_file import load_config
from ezr.errors import ConfigError
from ezr.limits import MAX_FOOTSTEPS
from ezr.params import Config, GaitParams, RobotParams, StepLimits
from ezr.planning.footstep_check import landing_problem, relative_pose, sole_corners
from ezr.planning.footstep_plan import (
    Footstep,
    FootstepPlan,
    arc,
    backward,
    check_plan,
    check_timing,
    footstep_plan,
    from_schedule,
    from_velocity,
    sidestep,
    sole_distance,
    straight,
    turn_in_place,
)
from ezr.planning.footsteps import design_steps

ROBOTS = ("mari3", "g1", "talos")
WALKS = Path(__file__).resolve().parents[1] / "examples" / "walks"
#: Position [m] and heading [deg] tolerance of a generated final pose.
POSE_TOL_M = 1e-9
POSE_TOL_DEG = 1e-9


def _setup(name: str) -> tuple[Config, GaitParams, StepLimits, RobotParams]:
    config = robots.config(name)
    return config, config.gait, config.footsteps.limits, config.robot


def _plan(*rows: tuple) -> FootstepPlan:
    return FootstepPlan(tuple(Footstep(*row) for row in rows))


def _side_by_side(plan: FootstepPlan, width: float) -> tuple[float, float, float]:
    """The final stance's midpoint and heading [m, m, deg], checked side by side."""
    a, b = plan.final
    assert {a.foot, b.foot} == {"left", "right"}
    left, right = (a, b) if a.foot == "left" else (b, a)
    forward, lateral, turn = relative_pose(right, left)
    assert abs(forward) < POSE_TOL_M and abs(turn) < POSE_TOL_DEG
    assert lateral == pytest.approx(width, abs=POSE_TOL_M)
    return (left.x_m + right.x_m) / 2, (left.y_m + right.y_m) / 2, left.yaw_deg


# --- the straight walk is the designer's ------------------------------------------------


@pytest.mark.parametrize("name", ROBOTS)
@pytest.mark.parametrize(("steps", "first"), [(10, "right"), (2, "right"), (5, "left")])
def test_straight_is_the_designers_footsteps(name, steps, first):
    config = robots.config(name).replace(gait={"steps": steps, "first_support": first})
    plan = straight(config.gait)
    designs = design_steps(config)
    assert plan.steps == len(designs) == steps
    assert plan.first_support == first
    for (support, liftoff, landing), d in zip(plan.swings(), designs, strict=True):
        assert plan.rows[support].foot == d.support
        np.testing.assert_allclose(plan.rows[support].pose[:2], d.sole_world[:2], atol=1e-15)
        np.testing.assert_allclose(plan.rows[liftoff].pose[:2], d.swing_from_world[:2], atol=1e-15)
        np.testing.assert_allclose(plan.rows[landing].pose[:2], d.swing_to_world[:2], atol=1e-15)
        assert plan.rows[landing].yaw_deg == 0.0
    # Today's straight walk keeps every robot's own step limits.
    check_plan(plan, config.robot, config.gait, config.footsteps.limits)
    assert footstep_plan(config) == plan


def test_straight_durations_and_samples_are_todays():
    config = Config()
    plan = straight(config.gait)
    g = config.gait
    expected = [(g.single_support_s, g.double_support_s)] * (g.steps - 1)
    assert plan.durations(g) == [*expected, (g.single_support_s, g.stop_s)]
    total = g.start_s + g.stop_s + g.steps * g.single_support_s
    total += (g.steps - 1) * g.double_support_s
    assert plan.total_samples(g, config.planner.dt_s) == round(total / config.planner.dt_s) + 1


def test_a_footsteps_own_durations_replace_the_gaits():
    g = GaitParams()
    plan = _plan(("left", 0, 0.08), ("right", 0, -0.08), ("left", 0.08, 0.08, 0, 0.5, 0.3),
                 ("right", 0.08, -0.08, 0, None, 1.5))  # fmt: skip
    assert plan.durations(g) == [(0.5, 0.3), (g.single_support_s, 1.5)]
    assert plan.total_samples(g, 0.001) == round((g.start_s + 0.8 + 0.4 + 1.5) / 0.001) + 1


# --- the generators ---------------------------------------------------------------------


@pytest.mark.parametrize("name", ROBOTS)
@pytest.mark.parametrize("turn", [90.0, -90.0, 30.0])
def test_arc_ends_on_the_circle_at_the_heading(name, turn):
    _, gait, limits, robot = _setup(name)
    plan = arc(gait, limits, 0.6, turn)
    check_plan(plan, robot, gait, limits)
    x, y, heading = _side_by_side(plan, gait.step_width_m)
    phi = math.radians(turn)
    assert heading == pytest.approx(turn, abs=POSE_TOL_DEG)
    on_circle = (0.6 * math.sin(abs(phi)), 0.6 * math.copysign(1 - math.cos(phi), phi))
    assert (x, y) == pytest.approx(on_circle, abs=POSE_TOL_M)
    # Every landing's sole center is half a step width off the circle, on its side.
    center = np.array([0.0, math.copysign(0.6, turn)])
    inner = "left" if turn > 0 else "right"
    for row in plan.landings:
        r = np.hypot(*(np.array([row.x_m, row.y_m]) - center))
        offset = -gait.step_width_m / 2 if row.foot == inner else gait.step_width_m / 2
        assert r == pytest.approx(0.6 + offset, abs=1e-12)
    assert plan.rows[2].foot == inner  # the inner foot leads


@pytest.mark.parametrize("name", ROBOTS)
@pytest.mark.parametrize("turn", [180.0, -180.0, 45.0])
def test_turn_in_place_turns_about_the_midpoint(name, turn):
    _, gait, limits, robot = _setup(name)
    plan = turn_in_place(gait, limits, turn, robot=robot)
    check_plan(plan, robot, gait, limits)
    x, y, heading = _side_by_side(plan, gait.step_width_m)
    assert (x, y, heading) == pytest.approx((0.0, 0.0, turn), abs=POSE_TOL_M)
    assert plan.rows[2].foot == ("left" if turn > 0 else "right")
    # The midpoint never leaves the origin: each pair's feet are symmetric about it.
    for a, b in zip(plan.landings[::2], plan.landings[1::2], strict=True):
        assert (a.x_m + b.x_m, a.y_m + b.y_m) == pytest.approx((0.0, 0.0), abs=1e-12)


def test_turn_in_place_without_the_soles_turns_at_the_yaw_limit_and_may_overlap():
    gait, limits = GaitParams(), StepLimits()
    plan = turn_in_place(gait, limits, 180.0)
    assert plan.steps == 12  # 6 pairs of 30°
    with pytest.raises(ConfigError, match=r"footstep 3 \(left\): the soles overlap"):
        check_plan(plan, RobotParams(), gait, limits)


@pytest.mark.parametrize("name", ROBOTS)
@pytest.mark.parametrize("direction", ["right", "left"])
def test_sidestep_moves_the_midpoint(name, direction):
    _, gait, limits, robot = _setup(name)
    plan = sidestep(gait, limits, 0.3, direction)
    check_plan(plan, robot, gait, limits)
    sign = 1.0 if direction == "left" else -1.0
    assert _side_by_side(plan, gait.step_width_m) == pytest.approx(
        (0.0, sign * 0.3, 0.0), abs=1e-12
    )
    assert plan.rows[2].foot == direction
    widths = [relative_pose(plan.rows[s], plan.rows[i])[1] for s, _, i in plan.swings()]
    assert max(abs(w) for w in widths) <= limits.max_width_m + 1e-12


@pytest.mark.parametrize("name", ROBOTS)
def test_backward_walks_back(name):
    _, gait, limits, robot = _setup(name)
    plan = backward(gait, limits, 0.6)
    check_plan(plan, robot, gait, limits)
    assert _side_by_side(plan, gait.step_width_m) == pytest.approx((-0.6, 0.0, 0.0), abs=1e-12)
    assert plan.first_support == gait.first_support
    assert all(relative_pose(plan.rows[s], plan.rows[i])[0] <= 0 for s, _, i in plan.swings())


@pytest.mark.parametrize("steps", [2, 3, 10])
def test_a_forward_velocity_command_is_the_straight_walk(steps):
    gait = GaitParams(steps=steps)
    period = gait.single_support_s + gait.double_support_s
    plan = from_velocity(gait, StepLimits(), gait.stride_m / period, 0.0, 0.0,
                         (steps - 1) * period)  # fmt: skip
    reference = straight(gait)
    assert plan.steps == reference.steps
    for a, b in zip(plan.rows, reference.rows, strict=True):
        assert a.foot == b.foot
        np.testing.assert_allclose(a.pose, b.pose, atol=1e-12)


@pytest.mark.parametrize("name", ROBOTS)
def test_a_turning_command_integrates_the_unicycle(name):
    _, gait, limits, robot = _setup(name)
    period = gait.single_support_s + gait.double_support_s
    v, w, n = 0.05, 0.2, 8  # a circle of radius v / w = 0.25 m
    plan = from_velocity(gait, limits, v, 0.0, w, n * period, robot=robot)
    check_plan(plan, robot, gait, limits)
    x, y, heading = _side_by_side(plan, gait.step_width_m)
    theta = w * n * period
    assert heading == pytest.approx(math.degrees(theta), abs=1e-9)
    # The final midpoint is the unicycle's pose: on the circle of radius v / w.
    r = v / w
    assert (x, y) == pytest.approx((r * math.sin(theta), r * (1 - math.cos(theta))), abs=1e-9)


@pytest.mark.parametrize("name", ROBOTS)
@pytest.mark.parametrize(
    "command", [(0.6, 0.0, 0.0), (0.0, 0.4, 0.0), (0.2, -0.3, 1.5), (-0.4, 0.0, -2.0)]
)
def test_fast_commands_are_clipped_to_the_limits(name, command):
    _, gait, limits, robot = _setup(name)
    plan = from_velocity(gait, limits, *command, 4.0, robot=robot)
    check_plan(plan, robot, gait, limits)
    _side_by_side(plan, gait.step_width_m)


def test_a_schedule_replans_from_the_current_stance():
    gait, limits, robot = GaitParams(), StepLimits(), RobotParams()
    period = gait.single_support_s + gait.double_support_s
    first = from_schedule(gait, limits, [(0.1, 0.0, 0.3, 3 * period)], robot=robot)
    # Replan from a stance reached mid-walk: the last two footsteps, the left first.
    left, right = sorted(first.rows[-3:-1], key=lambda r: r.foot != "left")
    support = first.rows[-2].foot
    again = from_schedule(gait, limits, [(0.1, 0.0, -0.3, 2 * period), (0.05, 0.0, 0.0, period)],
                          start=(left, right), first_support=support, robot=robot)  # fmt: skip
    assert again.start == (left, right)
    assert again.first_support == support
    check_plan(again, robot, gait, limits)
    with pytest.raises(ConfigError, match=r"start has feet \(right, left\)"):
        from_schedule(gait, limits, [(0.1, 0, 0, 1.0)], start=(right, left))
    with pytest.raises(ConfigError, match=r"command segment 2: duration_s=0.0 must be > 0"):
        from_schedule(gait, limits, [(0.1, 0, 0, 1.0), (0.1, 0, 0, 0.0)])
    with pytest.raises(ConfigError, match=r"command segment 1: vx_mps=nan must be a finite"):
        from_velocity(gait, limits, math.nan, 0, 0, 1.0)
    with pytest.raises(ConfigError, match=r"first_support='up' is not valid"):
        from_velocity(gait, limits, 0.1, 0, 0, 1.0, first_support="up")


@pytest.mark.parametrize(
    ("make", "match"),
    [
        (lambda g, lim: arc(g, lim, 0.05, 90.0), r"radius_m=0.05 is inside the stance"),
        (lambda g, lim: arc(g, lim, 0.6, 0.0), r"turn_deg=0.0 does not turn"),
        (lambda g, lim: turn_in_place(g, lim, math.inf), r"turn_deg=inf must be a finite"),
        (lambda g, lim: sidestep(g, lim, 0.3, "up"), r"direction='up' is not valid"),
        (lambda g, lim: sidestep(g, lim, -0.3, "left"), r"distance_m=-0.3 must be > 0"),
        (lambda g, lim: backward(g, lim, 0.0), r"distance_m=0.0 must be > 0"),
        (lambda g, lim: backward(g, lim, 90.0), r"needs \d+ steps: at most 1000"),
        (
            lambda g, lim: arc(dataclasses.replace(g, stride_m=0.0), lim, 0.6, 90.0),
            r"stride_m=0.0 does not advance",
        ),
        (lambda g, lim: from_velocity(g, lim, 0.1, 0, 0, 601.0), r"needs 1003 steps"),
        (lambda g, lim: sidestep(g, StepLimits(max_width_m=0.16), 0.3, "left"), r"no room"),
        (
            lambda g, lim: turn_in_place(
                g, StepLimits(max_width_m=0.17, min_gap_m=0.045), 90.0, robot=RobotParams()
            ),
            r"a turn of turn_deg=90.0 finds no turn per pair of at least 3\.[78]° that keeps the "
            r"step limits on any stance up to max_width_m=0.17: footstep 3 \(left\): the soles",
        ),
    ],
)
def test_generator_errors_name_the_figure(make, match):
    with pytest.raises(ConfigError, match=match):
        make(GaitParams(), StepLimits())


# --- the limits -------------------------------------------------------------------------

START = (("left", 0.0, 0.08), ("right", 0.0, -0.08))


@pytest.mark.parametrize(
    ("landings", "match"),
    [
        ([("left", 0.25, 0.08), ("right", 0.25, -0.08)],
         r"footstep 3 \(left\): step length 0.250 m exceeds max_length_m=0.2 \(the landing "
         r"ahead of the support sole, footstep 2\)"),
        ([("right", -0.22, -0.08), ("left", -0.22, 0.08)],
         r"footstep 3 \(right\): step length 0.220 m exceeds max_length_m=0.2 \(the landing "
         r"behind"),
        ([("left", 0.08, 0.03), ("right", 0.08, -0.08)],
         r"footstep 3 \(left\): step width 0.110 m is below min_width_m=0.13 \(the landing's "
         r"distance to the left of the support sole, footstep 2\)"),
        ([("right", 0.0, -0.25), ("left", 0.0, 0.08)],
         r"footstep 3 \(right\): step width 0.330 m exceeds max_width_m=0.3"),
        ([("left", 0.05, 0.09, 35.0), ("right", 0.05, -0.08)],
         r"footstep 3 \(left\): yaw change 35.0° exceeds max_yaw_deg=30.0 \(the landing "
         r"relative to the support sole, footstep 2\)"),
        ([("right", 0.1, -0.1, -20.0), ("left", 0.2, 0.08, 0.0), ("right", 0.3, -0.08, 15.0)],
         r"footstep 5 \(right\): yaw change 35.0° exceeds max_yaw_deg=30.0 \(the swing foot "
         r"from lift-off, footstep 3, to landing\)"),
        ([("left", 0.0, 0.05, 25.0), ("right", 0.0, -0.08)],
         r"footstep 3 \(left\): the soles overlap, closer than min_gap_m=0.01 \(the landing "
         r"and the support sole, footstep 2\)"),
        ([("right", 0.124, -0.106, -17.0), ("left", 0.262, 0.003, -12.0), ("right", 0.262, -0.13)],
         r"footstep 4 \(left\): the swing sole passes 0.005 m from the support sole \(footstep "
         r"3\), closer than min_gap_m=0.01 \(at \d+ % of its straight path from lift-off, "
         r"footstep 1\)"),
    ],
)  # fmt: skip
def test_every_limit_names_the_footstep_the_value_and_the_limit(landings, match):
    plan = _plan(*START, *landings)
    with pytest.raises(ConfigError, match=match):
        check_plan(plan, RobotParams(), GaitParams(), StepLimits())


def test_the_gap_at_a_landing_is_measured_between_the_rectangles():
    limits = StepLimits(min_width_m=0.1, min_gap_m=0.035)
    plan = _plan(*START, ("left", 0.0, 0.07), ("right", 0.0, -0.08))
    with pytest.raises(ConfigError, match=r"footstep 3 \(left\): the soles are 0.030 m apart, "
                       r"closer than min_gap_m=0.035"):  # fmt: skip
        check_plan(plan, RobotParams(), GaitParams(), limits)


@pytest.mark.parametrize(
    ("start", "match"),
    [
        ((("left", 0.0, 0.05), ("right", 0.0, -0.05)),
         r"footstep 2 \(right\): step width 0.100 m is below min_width_m=0.13 \(the standing "
         r"right sole's distance to the right of the support sole, footstep 1\)"),
        ((("left", 0.0, 0.08, 0.0), ("right", 0.0, -0.08, 40.0)),
         r"footstep 2 \(right\): yaw change 40.0° exceeds max_yaw_deg=30.0 \(the standing right"),
    ],
)  # fmt: skip
def test_the_standing_start_keeps_the_limits(start, match):
    plan = _plan(*start, ("left", 0.05, 0.05), ("right", 0.05, -0.05))
    with pytest.raises(ConfigError, match=match):
        check_plan(plan, RobotParams(), GaitParams(), StepLimits())


def test_a_step_too_short_for_the_swing_is_refused():
    plan = _plan(*START, ("left", 0.08, 0.08, 0.0, 0.15), ("right", 0.08, -0.08))
    with pytest.raises(ConfigError, match=r"footstep 3 \(left\): single_support_s=0.15 is too "
                       r"short .* 2 \* swing_rise_s = 0.2"):  # fmt: skip
        check_plan(plan, RobotParams(), GaitParams(), StepLimits())


@pytest.mark.parametrize(
    ("timing", "match"),
    [
        ((0.4005, None), r"footstep 3 \(left\): single_support_s=0.4005 is not a whole number"),
        ((None, 0.01), r"footstep 3 \(left\): double_support_s=0.01 is too short: a phase needs"),
        ((3.8, None), r"footstep 3 \(left\): single_support_s=3.8 is too long for the pendulum"),
    ],
)
def test_a_footsteps_durations_are_checked_against_the_control_period(timing, match):
    plan = _plan(*START, ("left", 0.08, 0.08, 0.0, *timing), ("right", 0.08, -0.08))
    with pytest.raises(ConfigError, match=match):
        check_timing(plan, Config())


def test_a_walk_of_too_many_samples_is_refused():
    stops = [(("left", "right")[k % 2], 0.0, (0.08, -0.08)[k % 2], 0.0, None, 99.0)
             for k in range(5)]  # fmt: skip
    check_timing(_plan(*START, *stops[:4]), Config())
    with pytest.raises(ConfigError, match=r"the walk would have 498\d+ samples \(5 steps at "
                       r"dt_s=0.001\): at most 400000"):  # fmt: skip
        check_timing(_plan(*START, *stops), Config())


# --- the soles' distance ----------------------------------------------------------------


def _boundary(corners: np.ndarray, n: int = 400) -> np.ndarray:
    s = np.linspace(0.0, 1.0, n, endpoint=False)[:, None]
    return np.concatenate([(1 - s) * corners[i] + s * corners[(i + 1) % 4] for i in range(4)])


def _inside(points: np.ndarray, corners: np.ndarray) -> np.ndarray:
    edges = np.roll(corners, -1, 0) - corners
    cross = edges[:, 0] * (points[:, None, 1] - corners[:, 1]) - edges[:, 1] * (
        points[:, None, 0] - corners[:, 0]
    )
    return np.all(cross >= 0, axis=1)


@given(st.lists(st.floats(-0.4, 0.4), min_size=2, max_size=2), st.floats(-3.2, 3.2),
       st.floats(-3.2, 3.2))  # fmt: skip
def test_sole_distance_is_the_brute_force_distance(xy, yaw_a, yaw_b):
    a = sole_corners(np.array([0.0, 0.0, yaw_a]), 0.22, 0.12)
    b = sole_corners(np.array([xy[0], xy[1], yaw_b]), 0.22, 0.12)
    pa, pb = _boundary(a), _boundary(b)
    apart = np.sqrt(((pa[:, None] - pb[None]) ** 2).sum(-1)).min()
    overlap = _inside(pa, b).any() or _inside(pb, a).any()
    spacing = 0.22 / 400
    got = float(sole_distance(a, b))
    if overlap:
        assert got == 0.0 or got < spacing
    else:
        assert got == pytest.approx(apart, abs=spacing)


@settings(max_examples=400)  # cheap: a few hundred poses near the support sole
@given(st.lists(st.floats(-0.3, 0.3), min_size=2, max_size=2), st.floats(-3.2, 3.2),
       st.floats(-3.2, 3.2), st.floats(0.0, 0.05))  # fmt: skip
def test_the_gap_checks_shortcut_clears_only_soles_farther_than_the_gap(xy, yaw_a, yaw_b, gap):
    # The separation along the support sole's axes is a lower bound of the distance: what
    # it clears, the polygons' distance clears too (the check's verdicts are unchanged).
    from ezr.planning.footstep_check import _apart_by_more

    support = Footstep("right", 0.1, -0.05, math.degrees(yaw_a))
    pose = np.array([[support.x_m + xy[0], support.y_m + xy[1], yaw_b]])
    if _apart_by_more(pose, support, (0.22, 0.12), gap):
        distance = sole_distance(sole_corners(pose[0], 0.22, 0.12),
                                 sole_corners(support.pose, 0.22, 0.12))  # fmt: skip
        assert float(distance) > gap


def test_the_gap_checks_shortcut_takes_a_walks_steps() -> None:
    from ezr.planning.footstep_check import _apart_by_more, _path_poses

    _, gait, _, robot = _setup("mari3")
    support = Footstep("right", 0.0, -gait.step_width_m / 2)
    liftoff = Footstep("left", -0.1, gait.step_width_m / 2)
    landing = Footstep("left", 0.1, gait.step_width_m / 2, 10.0)
    path = _path_poses(liftoff, landing)
    assert _apart_by_more(path, support, (robot.foot_length_m, robot.foot_width_m), 0.01)


# --- random plans -----------------------------------------------------------------------


@st.composite
def random_plans(draw: st.DrawFn) -> FootstepPlan:
    """Random small steps from a side-by-side stance: some feasible, some not."""
    width = draw(st.floats(0.1, 0.3))
    rows = [Footstep("left", 0.0, width / 2), Footstep("right", 0.0, -width / 2)]
    foot = draw(st.sampled_from(["left", "right"]))
    last = {"left": rows[0], "right": rows[1]}
    for _ in range(draw(st.integers(2, 8))):
        support = last["right" if foot == "left" else "left"]
        forward, lateral = draw(st.floats(-0.25, 0.25)), draw(st.floats(0.05, 0.35))
        yaw = support.yaw_deg + draw(st.floats(-40.0, 40.0))
        side = 1.0 if foot == "left" else -1.0
        c, s = math.cos(support.yaw_rad), math.sin(support.yaw_rad)
        row = Footstep(foot, support.x_m + c * forward - s * side * lateral,
                       support.y_m + s * forward + c * side * lateral, yaw)  # fmt: skip
        rows.append(row)
        last[foot] = row
        foot = "right" if foot == "left" else "left"
    return FootstepPlan(tuple(rows))


@given(random_plans(), st.sampled_from(ROBOTS))
def test_random_plans_pass_or_name_a_footstep(plan, name):
    _, gait, limits, robot = _setup(name)
    try:
        check_plan(plan, robot, gait, limits)
    except ConfigError as exc:
        assert str(exc).startswith("footstep "), str(exc)
        number = int(str(exc).split()[1])
        assert 2 <= number <= len(plan.rows)
    else:  # a plan that passes keeps every limit at every landing, by an independent count
        for support, liftoff, i in plan.swings():
            forward, _, turn = relative_pose(plan.rows[support], plan.rows[i])
            assert abs(forward) <= limits.max_length_m + 1e-9
            assert abs(turn) <= limits.max_yaw_deg + 1e-9
            size = (robot.foot_length_m, robot.foot_width_m)
            gap = sole_distance(sole_corners(plan.rows[i].pose, *size),
                                sole_corners(plan.rows[support].pose, *size))  # fmt: skip
            assert gap >= limits.min_gap_m - 1e-9
            assert landing_problem(plan.rows[support], plan.rows[liftoff], plan.rows[i], robot,
                                   limits) is None  # fmt: skip


# --- the one entry point and the example walks ------------------------------------------


@pytest.mark.parametrize("name", ROBOTS)
@pytest.mark.parametrize("example", sorted(p.name for p in WALKS.glob("*.toml")))
def test_every_example_walk_is_planned_for_every_robot(name, example):
    config = load_config(WALKS / example, robots.config(name))
    assert config.planner.iamr_mode == "multibody" and config.stabilizer.type == "dcm"
    plan = footstep_plan(config)
    _side_by_side(plan, plan.rows[0].y_m - plan.rows[1].y_m)


def test_the_example_walks_end_where_the_issue_says():
    def final(example: str) -> tuple[float, float, float]:
        config = load_config(WALKS / example)
        return _side_by_side(footstep_plan(config), config.gait.step_width_m)

    assert final("arc.toml") == pytest.approx((0.6, 0.6, 90.0), abs=1e-9)
    assert final("turn_in_place.toml") == pytest.approx((0.0, 0.0, 180.0), abs=1e-9)
    assert final("sidestep.toml") == pytest.approx((0.0, -0.3, 0.0), abs=1e-9)
    assert final("backward.toml") == pytest.approx((-0.6, 0.0, 0.0), abs=1e-9)


def test_footstep_plan_names_the_walk_or_the_file(tmp_path):
    config = Config().replace(footsteps={"walk": "arc", "radius_m": 0.05})
    with pytest.raises(ConfigError, match=r"^\[footsteps\] walk='arc' \(radius_m=0.05, "
                       r"turn_deg=90.0\): radius_m=0.05 is inside the stance"):  # fmt: skip
        footstep_plan(config)
    tight = Config().replace(footsteps={"walk": "arc", "max_length_m": 0.01})
    assert (
        footstep_plan(tight).steps
        > footstep_plan(Config().replace(footsteps={"walk": "arc"})).steps
    )
    path = tmp_path / "wide.csv"
    path.write_text("foot,x_m,y_m,yaw_deg\nleft,0,0.08,0\nright,0,-0.08,0\nleft,0.3,0.08,0\n"
                    "right,0.3,-0.08,0\n")  # fmt: skip
    with pytest.raises(ConfigError, match=r"^footstep list '.*wide.csv': footstep 3 \(left\): "
                       r"step length 0.300 m exceeds max_length_m=0.2"):  # fmt: skip
        footstep_plan(Config().replace(footsteps={"file": str(path)}))


def test_a_plan_refuses_what_is_not_a_plan():
    with pytest.raises(ConfigError, match=r"footstep plan of 3 footsteps is too short"):
        _plan(*START, ("left", 0.1, 0.08))
    with pytest.raises(ConfigError, match=r"footstep 1 \(right\) must be the left foot"):
        _plan(START[1], START[0], ("left", 0.1, 0.08), ("right", 0.1, -0.08))
    with pytest.raises(ConfigError, match=r"footstep 4 \(left\) follows a left landing"):
        _plan(*START, ("left", 0.1, 0.08), ("left", 0.2, 0.08))
    with pytest.raises(ConfigError, match=r"footstep 2 \(right\) is a standing sole"):
        _plan(START[0], (*START[1], 0.0, 0.4), ("left", 0.1, 0.08), ("right", 0.1, -0.08))
    rows = [Footstep("left", 0, 0.08), Footstep("right", 0, -0.08)]
    rows += [
        Footstep(("left", "right")[k % 2], 0, (0.08, -0.08)[k % 2])
        for k in range(MAX_FOOTSTEPS + 1)
    ]
    with pytest.raises(ConfigError, match=r"of 1001 steps is too long: at most 1000"):
        FootstepPlan(tuple(rows))
    with pytest.raises(ConfigError, match=r"foot='middle' is not valid: use left or right"):
        Footstep("middle", 0, 0)  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match=r"yaw_deg=nan must be a finite number"):
        Footstep("left", 0, 0, math.nan)
    with pytest.raises(ConfigError, match=r"single_support_s=0.0 must be > 0"):
        Footstep("left", 0, 0, 0, 0.0)
    assert Footstep("left", 0, 0, 90.0).yaw_rad == pytest.approx(math.pi / 2)
