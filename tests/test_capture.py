"""The pendulum's capturability bound of a push, against a numerical integration."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from ezr.errors import ConfigError
from ezr.pattern import SUPPORT_LEFT, Pattern
from ezr.sim.capture import push_bound
from ezr.sim.loop import Push

HALF = (0.11, 0.06)
STEP_MAX, STEP_IN = 0.08, 0.02


def _mid_single(pattern, side: str = "right") -> tuple[float, dict]:  # type: ignore[no-untyped-def]
    """The middle of the walk's first single support on ``side`` and that phase."""
    phase = next(p for p in pattern.phases if p["kind"] == "single" and p["support"] == side)
    return 0.5 * (phase["t_start"] + phase["t_end"]), phase


def _best_controller(
    pattern: Pattern, push: Push, magnitude: float, half: tuple[float, float] = HALF
) -> tuple[float, float, float]:
    """The DCM along the push at its end and at touch-down, and the stance sole's far
    edge, with the ZMP held on that edge from the push's start (c̈ = ω² (c - p) + f/m,
    integrated by scipy)."""
    meta = pattern.meta
    k0 = int(np.searchsorted(pattern.t, push.start_s))
    left = int(pattern.support[k0]) == SUPPORT_LEFT
    stance = (pattern.foot_left if left else pattern.foot_right)[k0]
    omega = math.sqrt(meta["gravity"] / (pattern.com_pos[k0, 2] - stance[2]))
    d = np.asarray(push.force[:2]) / math.hypot(*push.force[:2])
    edge = stance[:2] + np.sign(d) * np.asarray(half)  # axis-aligned pushes only
    f = magnitude * d / meta["mass"]
    t_end = push.start_s + push.duration_s
    t_down = next(p["t_end"] for p in pattern.phases if p["t_start"] <= push.start_s < p["t_end"])

    def rhs(t, y):  # type: ignore[no-untyped-def]
        acc = omega**2 * (y[:2] - edge) + (f if t < t_end else 0.0)
        return np.concatenate([y[2:], acc])

    y0 = np.concatenate([pattern.com_pos[k0, :2], pattern.com_vel[k0, :2]])
    sol = solve_ivp(rhs, (push.start_s, t_down), y0, t_eval=[t_end, t_down], rtol=1e-10,
                    atol=1e-12, max_step=1e-3)  # fmt: skip
    dcm = sol.y[:2] + sol.y[2:] / omega
    return float(dcm[:, 0] @ d), float(dcm[:, 1] @ d), float(edge @ d)


@pytest.mark.parametrize("side", ["left", "right"])
@pytest.mark.parametrize("heading_deg", [0, 90, 180, 270])
def test_the_bound_is_where_the_best_controller_stops_catching(patterns, heading_deg, side) -> None:  # type: ignore[no-untyped-def]
    pattern = patterns["euler"]
    start, phase = _mid_single(pattern, side)
    h = math.radians(heading_deg)
    direction = (round(math.cos(h)), round(math.sin(h)), 0.0)
    push = Push(force=direction, start_s=start, duration_s=0.1)
    bound = push_bound(pattern, push, HALF, step_max_m=STEP_MAX, step_inward_m=STEP_IN)
    assert bound.step_n >= bound.ankle_n > 0.0
    # The ankles alone: the DCM is on the sole's edge at the push's end.
    end_in, _, edge = _best_controller(pattern, push, 0.999 * bound.ankle_n)
    end_out, _, _ = _best_controller(pattern, push, 1.001 * bound.ankle_n)
    assert end_in < edge < end_out
    assert abs(_best_controller(pattern, push, bound.ankle_n)[0] - edge) < 1e-6
    if bound.step_n > bound.ankle_n:  # one step: the DCM on the moved foot's far edge
        swing = pattern.foot_left if bound.support == "right" else pattern.foot_right
        k_down = int(np.searchsorted(pattern.t, phase["t_end"]))
        d = np.asarray(direction[:2])
        outward = np.array([0.0, 1.0 if bound.support == "right" else -1.0])
        move = STEP_MAX * abs(d[0]) + (STEP_MAX if d @ outward > 0 else STEP_IN) * abs(d[1])
        far = swing[k_down, :2] @ d + HALF[0] * abs(d[0]) + HALF[1] * abs(d[1]) + move
        _, down, _ = _best_controller(pattern, push, bound.step_n)
        assert abs(down - far) < 1e-6
        # ... and the step the bound's own force needs is that move.
        at_bound = Push(force=tuple(bound.step_n * np.asarray(direction)), start_s=start)
        needed = push_bound(pattern, at_bound, HALF, step_max_m=STEP_MAX,
                            step_inward_m=STEP_IN).step_needed_m  # fmt: skip
        assert needed == pytest.approx(move, abs=1e-9)


def test_a_push_toward_the_support_foots_outside_gets_no_help_from_a_step(patterns) -> None:  # type: ignore[no-untyped-def]
    pattern = patterns["euler"]
    start, _ = _mid_single(pattern)  # on the right foot: -y is its outside
    push = Push(force=(0.0, -1.0, 0.0), start_s=start)
    wide = push_bound(pattern, push, HALF, step_max_m=0.3, step_inward_m=STEP_IN)
    none = push_bound(pattern, push, HALF)
    crossing = push_bound(pattern, push, HALF, step_max_m=0.3, step_inward_m=0.3)
    assert wide.support == "right"
    assert wide.step_n == wide.ankle_n == none.ankle_n
    assert crossing.step_n > wide.step_n  # a cross-over step would


def test_a_margin_and_a_smaller_step_lower_the_bound(patterns) -> None:  # type: ignore[no-untyped-def]
    pattern = patterns["euler"]
    start, _ = _mid_single(pattern)
    push = Push(force=(1.0, 0.0, 0.0), start_s=start)
    full = push_bound(pattern, push, HALF, step_max_m=STEP_MAX)
    inner = push_bound(pattern, push, HALF, zmp_margin_m=0.015, step_max_m=STEP_MAX)
    assert inner.step_n < full.step_n
    assert push_bound(pattern, push, HALF, step_max_m=0.04).step_n < full.step_n


def test_a_push_across_phases_has_no_bound(patterns) -> None:  # type: ignore[no-untyped-def]
    pattern = patterns["euler"]
    phase = [p for p in pattern.phases if p["kind"] == "single"][1]
    late = Push(force=(1.0, 0.0, 0.0), start_s=phase["t_end"] - 0.05, duration_s=0.1)
    with pytest.raises(ConfigError, match="within one single support"):
        push_bound(pattern, late, HALF)
    with pytest.raises(ConfigError, match="horizontal direction"):
        push_bound(pattern, Push(force=(0.0, 0.0, 5.0), start_s=phase["t_start"]), HALF)


def test_a_push_above_the_com_on_a_rigid_body_acts_as_its_moment(patterns) -> None:  # type: ignore[no-untyped-def]
    pattern = patterns["euler"]
    start, _ = _mid_single(pattern)
    push = Push(force=(0.0, -1.0, 0.0), start_s=start)
    at_com = push_bound(pattern, push, HALF)
    z_c = pattern.com_pos[int(np.searchsorted(pattern.t, start)), 2]
    assert push_bound(pattern, push, HALF, push_height_m=z_c).ankle_n == pytest.approx(
        at_com.ankle_n
    )
    twice = push_bound(pattern, push, HALF, push_height_m=2 * z_c)
    assert twice.ankle_n == pytest.approx(at_com.ankle_n / 2)
    with pytest.raises(ConfigError, match="push_height_m=0"):
        push_bound(pattern, push, HALF, push_height_m=0.0)


def _dcm_at_second_landing(pattern, push: Push, magnitude: float, e_s: float, e_n: float,  # type: ignore[no-untyped-def]
                           t_down: float, t_double: float, t_single: float) -> float:  # fmt: skip
    """The DCM along the push when the support foot lands again, with the ZMP held on the
    stance sole's edge to the first touch-down, on the farther of the two soles' edges in
    the double support and on the landed sole's edge in its single support (c̈ = ω² (c -
    p) + f/m along the push, integrated by scipy)."""
    meta = pattern.meta
    k0 = int(np.searchsorted(pattern.t, push.start_s))
    stance = pattern.foot_right if int(pattern.support[k0]) != SUPPORT_LEFT else pattern.foot_left
    omega = math.sqrt(meta["gravity"] / (pattern.com_pos[k0, 2] - stance[k0, 2]))
    d = np.asarray(push.force[:2]) / math.hypot(*push.force[:2])
    t_end = push.start_s + push.duration_s

    def zmp(t: float) -> float:
        if t < t_down:
            return e_s
        return max(e_s, e_n) if t < t_down + t_double else e_n

    def rhs(t, y):  # type: ignore[no-untyped-def]
        f = magnitude / meta["mass"] if t < t_end else 0.0
        return [y[1], omega**2 * (y[0] - zmp(t)) + f]

    y0 = [pattern.com_pos[k0, :2] @ d, pattern.com_vel[k0, :2] @ d]
    t_land = t_down + t_double + t_single
    sol = solve_ivp(rhs, (push.start_s, t_land), y0, t_eval=[t_land], rtol=1e-11, atol=1e-13,
                    max_step=1e-3)  # fmt: skip
    return float(sol.y[0, -1] + sol.y[1, -1] / omega)


@pytest.mark.parametrize("second_support_s", [None, 0.12])
@pytest.mark.parametrize("heading_deg", [0, 90, 180, 270])
def test_two_steps_catch_up_to_where_the_second_landing_holds_the_dcm(  # type: ignore[no-untyped-def]
    patterns, heading_deg, second_support_s
) -> None:
    pattern = patterns["euler"]
    start, phase = _mid_single(pattern)  # on the right foot
    h = math.radians(heading_deg)
    d = np.array([round(math.cos(h)), round(math.sin(h))], dtype=float)
    push = Push(force=(d[0], d[1], 0.0), start_s=start, duration_s=0.1)
    bound = push_bound(pattern, push, HALF, step_max_m=STEP_MAX, step_inward_m=STEP_IN,
                       second_support_s=second_support_s)  # fmt: skip
    assert bound.two_steps_n >= bound.step_n >= bound.ankle_n > 0.0
    i = pattern.phases.index(phase)
    double, single = pattern.phases[i + 1], pattern.phases[i + 2]
    t_single = single["t_end"] - single["t_start"] if second_support_s is None else second_support_s

    def far(foot, t: float, outward: float) -> float:  # type: ignore[no-untyped-def]
        """The sole's farthest reach along d at t, moved as the adjustment allows."""
        k = min(int(np.searchsorted(pattern.t, t)), len(pattern.t) - 1)
        move = STEP_MAX * abs(d[0]) + (STEP_MAX if d[1] * outward > 0 else STEP_IN) * abs(d[1])
        return float(foot[k, :2] @ d + HALF[0] * abs(d[0]) + HALF[1] * abs(d[1]) + move)

    k0 = int(np.searchsorted(pattern.t, start))
    e_s = float(pattern.foot_right[k0, :2] @ d + HALF[0] * abs(d[0]) + HALF[1] * abs(d[1]))
    e_n = far(pattern.foot_left, phase["t_end"], +1.0)
    e_f = max(e_n, far(pattern.foot_right, single["t_end"], -1.0))
    args = (e_s, e_n, phase["t_end"], double["t_end"] - double["t_start"], t_single)
    if bound.two_steps_n > bound.step_n:  # the second landing holds the DCM on its edge
        assert _dcm_at_second_landing(pattern, push, bound.two_steps_n, *args) == pytest.approx(
            e_f, abs=1e-6
        )
    else:  # ... or a step at most is what stops more
        assert _dcm_at_second_landing(pattern, push, bound.step_n, *args) >= e_f - 1e-6


def test_outward_a_second_step_helps_only_if_it_comes_soon(patterns) -> None:  # type: ignore[no-untyped-def]
    pattern = patterns["euler"]
    start, _ = _mid_single(pattern)  # on the right foot: -y is its outside
    push = Push(force=(0.0, -1.0, 0.0), start_s=start)
    planned = push_bound(pattern, push, HALF, step_max_m=STEP_MAX, step_inward_m=STEP_IN)
    soon = push_bound(pattern, push, HALF, step_max_m=STEP_MAX, step_inward_m=STEP_IN,
                      second_support_s=0.05)  # fmt: skip
    assert planned.two_steps_n == planned.step_n == planned.ankle_n
    assert soon.two_steps_n > soon.ankle_n
    with pytest.raises(ConfigError, match=r"second_support_s=-0\.1"):
        push_bound(pattern, push, HALF, second_support_s=-0.1)


def test_a_weak_ankle_stops_the_cop_where_its_torque_runs_out(patterns) -> None:  # type: ignore[no-untyped-def]
    from ezr.sim.capture import AnkleReach

    pattern = patterns["euler"]
    start, _ = _mid_single(pattern)
    weight = pattern.meta["mass"] * pattern.meta["gravity"]
    weak = AnkleReach(offset_m=(-0.03, 0.0), torque_nm=(40.0, 1e6))  # forward reach 72 mm
    reach = -0.03 + 40.0 / weight
    assert reach < HALF[0] < 0.03 + 40.0 / weight  # short of the toe, past the heel
    forward = Push(force=(1.0, 0.0, 0.0), start_s=start)
    bound = push_bound(pattern, forward, HALF, ankles=weak)
    # The best controller with the ZMP on the torque's edge: the DCM reaches it as the push ends.
    k0 = int(np.searchsorted(pattern.t, start))
    short = (reach, HALF[1])
    end_in, _, edge = _best_controller(pattern, forward, 0.999 * bound.ankle_n, half=short)
    end_out, _, _ = _best_controller(pattern, forward, 1.001 * bound.ankle_n, half=short)
    assert end_in < edge < end_out
    assert edge == pytest.approx(pattern.foot_right[k0, 0] + reach)
    assert bound.ankle_n < push_bound(pattern, forward, HALF).ankle_n
    backward = Push(force=(-1.0, 0.0, 0.0), start_s=start)  # the heel is within its reach
    assert push_bound(pattern, backward, HALF, ankles=weak) == push_bound(pattern, backward, HALF)


def test_the_ankle_reach_of_the_packaged_robots() -> None:
    from ezr.robots.model import load_model
    from ezr.sim.capture import ankle_reach

    mari3 = ankle_reach(load_model(scene=False), "mari3")
    assert mari3.offset_m == pytest.approx((0.0, 0.0), abs=1e-9)  # the ankle over the sole center
    assert mari3.torque_nm == (100.0, 80.0)
