"""Step timing (ezr.control.step_timing): the trigger's arithmetic, the held plan, a push."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from ezr.control.phases import phase_timing
from ezr.control.step_kernel import P_ELAPSED, P_LENGTH, P_NEXT_DS
from ezr.control.step_timing import StepHold, hold_reference, inward_need
from ezr.errors import ConfigError
from ezr.params.loop import StabilizerParams

OMEGA = 3.4  # ω of a 0.85 m pendulum [1/s]
DT = 0.001
#: Agreement of closed forms evaluated two ways [m].
TOL_M = 1e-12


def test_inward_need_is_the_footstep_adjustments_arithmetic() -> None:
    # Independent: before the next double support's ramp the DCM's share of a ZMP step
    # is (1 - e^{-ωL}) / (ωL) e^{-ωt}; the step's share β at touch-down drops the e^{-ωt}.
    e, room, left, ds, share, band = 0.08, 0.05, 0.2, 0.23, 0.5, 0.02
    grow = math.exp(OMEGA * left)
    beta = (1.0 - math.exp(-OMEGA * ds)) / (OMEGA * ds)
    expected = (e * grow - share * room * (grow - 1.0) - band) / beta
    got = inward_need(e, room, left, ds, OMEGA, share, band)
    assert got == pytest.approx(expected, abs=TOL_M)
    # the room the ankles take lowers it; a sole without room counts none (not negative)
    assert inward_need(e, 0.0, left, ds, OMEGA, share, band) > got
    assert inward_need(e, -0.1, left, ds, OMEGA, share, band) == pytest.approx(
        inward_need(e, 0.0, left, ds, OMEGA, share, band), abs=TOL_M
    )


class _Reference:
    """The per-tick arrays a hold rewrites, on a straight walk at 0.2 m/s."""

    def __init__(self, n: int = 2000) -> None:
        self.t = DT * np.arange(n)
        x = 0.2 * self.t
        y = 0.03 * np.sin(2.0 * np.pi * self.t)
        self.com = np.column_stack([x, y, np.full(n, 0.85)])
        self.com_vel = np.gradient(self.com, DT, axis=0)
        self.zmp = self.com[:, :2] - 0.01
        self.q = np.column_stack([x, -x])
        self.foot_left = np.column_stack([x, np.full(n, 0.1), np.zeros(n)])
        self.foot_right = np.column_stack([x, np.full(n, -0.1), np.zeros(n)])
        self.support = np.repeat(np.array([0, 2, 0, 1], dtype=np.int64), n // 4)
        self.base_pos = self.com.copy()
        self.base_quat = np.tile([1.0, 0.0, 0.0, 0.0], (n, 1))
        self.yaw = None
        self.pitch = None

    def dcm(self) -> np.ndarray:
        return self.com[:, :2] + self.com_vel[:, :2] / OMEGA


def test_a_held_plan_stands_on_its_dcm_and_then_goes_on_as_planned() -> None:
    ref, old = _Reference(), _Reference()
    k0, ticks = 700, 300
    hold_reference(ref, k0, ticks, OMEGA)  # type: ignore[arg-type]
    n = ref.t.shape[0]
    xi = old.dcm()[k0]
    np.testing.assert_array_equal(ref.com[:k0], old.com[:k0])  # the past is not rewritten
    held = slice(k0, k0 + ticks)
    np.testing.assert_allclose(ref.dcm()[held], np.tile(xi, (ticks, 1)), atol=TOL_M)
    np.testing.assert_allclose(ref.zmp[held], np.tile(xi, (ticks, 1)), atol=TOL_M)
    np.testing.assert_array_equal(ref.support[held], np.full(ticks, old.support[k0]))
    np.testing.assert_array_equal(ref.foot_left[held], np.tile(old.foot_left[k0], (ticks, 1)))
    # ... then every row ``ticks`` later, the DCM and the ZMP as planned
    after, before = slice(k0 + ticks, n), slice(k0, n - ticks)
    np.testing.assert_allclose(ref.dcm()[after], old.dcm()[before], atol=TOL_M)
    np.testing.assert_array_equal(ref.zmp[after], old.zmp[before])
    np.testing.assert_array_equal(ref.support[after], old.support[before])
    # the CoM continuous (one tick's motion at most), its offset from the plan's decaying
    # as e^{-ω t}: ċ = ω (ξ - c) with the planned DCM
    step = np.abs(np.diff(ref.com[:, :2], axis=0)).max()
    assert step < 1.01 * np.abs(np.diff(old.com[:, :2], axis=0)).max() + 1e-6
    offset = ref.com[after, :2] - old.com[before, :2]
    decay = np.exp(-OMEGA * DT * np.arange(1, n - k0 - ticks + 1))[:, None]
    np.testing.assert_allclose(offset, offset[:1] / decay[:1] * decay, atol=TOL_M)
    assert np.abs(offset[0]).max() > 0.01  # the CoM did come to the DCM


@dataclasses.dataclass
class _Estimate:
    dcm: np.ndarray
    sole: np.ndarray


def test_the_trigger_fires_on_an_error_toward_the_outside_once_per_support() -> None:
    params = StabilizerParams(type="dcm")
    support = np.repeat(np.array([0, 2, 0, 1, 0], dtype=np.int64), [200, 470, 230, 470, 200])
    timing = phase_timing(support, DT)
    hold = StepHold(params, DT, OMEGA)
    assert hold.ticks == round(params.step_hold_s / DT)
    sole = np.array([[0.0, 0.085, 0.0], [0.0, -0.085, 0.0]])
    k = 200 + 235  # mid single support on the right foot
    zmp_ref, shrunk = np.array([0.0, -0.085]), np.array([0.09, 0.05])
    dcm_ref = np.array([0.0, -0.03])
    left = timing[k, P_LENGTH] - timing[k, P_ELAPSED]

    def fires(error_y: float, tick: int = k) -> bool:
        est = _Estimate(dcm_ref + np.array([0.0, error_y]), sole)
        return hold(tick, int(support[tick]), timing[tick], est, dcm_ref, zmp_ref, shrunk)  # type: ignore[arg-type]

    room = shrunk[1]
    threshold = params.step_inward_limit_m + params.step_hold_margin_m

    def need(error: float) -> float:
        return inward_need(error, room, left, timing[k, P_NEXT_DS], OMEGA,
                           params.step_ankle_share, params.step_deadband_m)  # fmt: skip

    small, large = 0.02, 0.12
    assert need(small) < threshold < need(large)
    assert not fires(+large)  # toward the swing foot: the next step takes it
    assert not fires(-small)
    assert fires(-large)
    assert not fires(-large, k + 1)  # once per single support
    assert not fires(-large, 200 + 470 - 50)  # nor within step_freeze_s of touch-down
    assert not fires(-large, 100)  # nor in double support


@pytest.mark.parametrize("heading", [0.0, 0.5 * np.pi, -2.4])
def test_the_trigger_measures_the_outside_along_the_turned_support_sole(heading: float) -> None:
    # A walk turned by `heading`: the same errors in the sole's frame give the same verdicts,
    # and an error along the heading (the next step's to take) never holds.
    params = StabilizerParams(type="dcm")
    support = np.repeat(np.array([0, 2, 0], dtype=np.int64), [200, 470, 230])
    timing = phase_timing(support, DT)
    c, s = np.cos(heading), np.sin(heading)

    def world(x: float, y: float) -> np.ndarray:
        return np.array([c * x - s * y, s * x + c * y])

    sole = np.zeros((2, 3))
    sole[0, :2], sole[1, :2] = world(0.0, 0.085), world(0.0, -0.085)
    zmp_ref, dcm_ref, shrunk = world(0.0, -0.085), world(0.0, -0.03), np.array([0.09, 0.05])
    k = 200 + 235

    def fires(forward: float, left: float) -> bool:
        hold = StepHold(params, DT, OMEGA)
        est = _Estimate(dcm_ref + world(forward, left), sole)
        return hold(k, 2, timing[k], est, dcm_ref, zmp_ref, shrunk, heading)  # type: ignore[arg-type]

    assert fires(0.0, -0.12) and not fires(0.0, -0.02) and not fires(0.0, 0.12)
    assert not fires(0.3, 0.0) and not fires(-0.3, 0.0)


def test_step_hold_s_is_validated() -> None:
    with pytest.raises(ConfigError, match=r"step_hold_s=0.0005 is shorter than the 1 ms"):
        StabilizerParams(type="dcm", step_hold_s=0.0005)
    with pytest.raises(ConfigError, match="step_hold_s"):
        StabilizerParams(type="dcm", step_hold_s=-0.1)
    assert StabilizerParams(type="dcm", step_hold_s=0.0).step_hold_s == 0.0


@pytest.mark.slow
def test_talos_pushed_toward_the_support_foots_outside_walks_with_the_hold_only() -> None:
    # 250 N for 0.1 s to the right at mid single support of the third step, on the
    # right foot, hardware profile draw 1 (benchmarks/talos_push.toml): the DCM runs
    # onto the outer edge; landing on schedule the left foot takes the weight with the
    # CoM 12 cm from it and the robot falls; held 0.4 s the sole brings the DCM back.
    from ezr import robots, walk
    from ezr.sim.perturb import Perturbation

    push = Perturbation(push_force_n=250.0, push_direction_deg=270.0)

    def fell(hold_s: float) -> bool:
        config = robots.config("talos").replace(
            gait={"steps": 6}, planner={"iamr_mode": "multibody"},
            stabilizer={"type": "dcm", "step_hold_s": hold_s},
            simulation={"profile": "hardware", "seed": 1},
        )  # fmt: skip
        return bool(walk.run(config, perturb=push).result.fell)

    assert not fell(StabilizerParams().step_hold_s)
    assert fell(0.0)


@pytest.mark.slow
def test_a_replanned_command_walk_follows_its_holds() -> None:
    # MARI-3 walking 0.2 m/s forward, replanned at every touch-down, pushed 140 N to the
    # right at mid single support of its second step on the right foot: held, the
    # touch-downs to come move with the hold and their replans with them; on schedule it
    # falls.
    from ezr import robots, walk
    from ezr.control.commands import Commands
    from ezr.sim.loop import Push

    commands = Commands(((0.2, 0.0, 0.0, 3.0),), horizon_steps=3)
    push = Push(force=(0.0, -140.0, 0.0), start_s=2.3995)

    def run(hold_s: float):  # type: ignore[no-untyped-def]
        config = robots.config("mari3").replace(
            planner={"iamr_mode": "multibody"}, stabilizer={"type": "dcm", "step_hold_s": hold_s},
            simulation={"seed": 1},
        )  # fmt: skip
        return walk.run_commands(config, commands, push=push).result

    held = run(StabilizerParams().step_hold_s)
    assert not held.fell and not held.meta["replan_failures"]
    assert abs(held.meta["commands"]["path_error_ratio"]) < 0.15
    assert run(0.0).fell
