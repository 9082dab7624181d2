"""The CoP's sweep and the body's twist per step, and the soles' contact softness."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from ezr import Config, walk
from ezr.errors import ConfigError
from ezr.sim.perturb import Perturbation
from ezr.sim.sway import JOIN_MARGIN_S, sway_metrics

DT = 0.001
SINGLE_S, DOUBLE_S = 0.4, 0.2


def _run(steps: int = 8, ramp_mps: float = 0.1, twist_rad: float = 0.01):  # type: ignore[no-untyped-def]
    """A synthetic run: in every single support the lateral ZMP ramps at ``ramp_mps``."""
    t = np.arange(0.0, steps * (SINGLE_S + DOUBLE_S) + DOUBLE_S, DT)
    intervals = [(DOUBLE_S + k * (SINGLE_S + DOUBLE_S), DOUBLE_S + k * (SINGLE_S + DOUBLE_S)
                  + SINGLE_S, 1 + k % 2) for k in range(steps)]  # fmt: skip
    zmp = np.zeros((t.size, 2))
    zmp[:, 0] = 0.045
    for t0, _, _ in intervals:
        inside = (t >= t0) & (t <= t0 + SINGLE_S)
        zmp[inside, 1] = ramp_mps * (t[inside] - t0)
    heading = 0.05 * t
    return SimpleNamespace(
        t=t,
        zmp_support=zmp,
        torso_yaw=np.angle(np.exp(1j * (heading + twist_rad * np.sin(7 * t)))),
        heading_ref=heading,
        single_support_intervals=lambda: intervals,
    )


def test_the_sweep_is_the_cops_range_within_each_single_support() -> None:
    run = _run()
    got = sway_metrics(run, np.ones(run.t.size, dtype=bool))  # type: ignore[arg-type]
    inner = SINGLE_S - 2 * JOIN_MARGIN_S
    assert got["cop_sweep_lateral_m"] == pytest.approx(0.1 * inner, abs=2 * 0.1 * DT)
    assert got["cop_sweep_sagittal_m"] == 0.0
    # The twist is the torso's yaw on the plan's heading, unwrapped: 2 × 0.01 rad.
    assert got["torso_twist_pp_deg"] == pytest.approx(np.degrees(0.02), rel=1e-3)


def test_steps_without_contact_or_outside_the_steady_walk_are_left_out() -> None:
    run = _run()
    run.zmp_support[run.t > 3.0] = np.nan  # no contact after 3 s: those steps do not count
    steady = run.t < 3.0
    got = sway_metrics(run, steady)  # type: ignore[arg-type]
    assert got["cop_sweep_lateral_m"] == pytest.approx(0.1 * (SINGLE_S - 2 * JOIN_MARGIN_S),
                                                       abs=2e-4)  # fmt: skip
    run.zmp_support[:] = np.nan
    assert sway_metrics(run, steady)["cop_sweep_lateral_m"] is None  # type: ignore[arg-type]


def test_the_soles_contact_softness_is_set_on_both_soles_and_the_floor() -> None:
    planned = walk.plan(Config().replace(gait={"steps": 2}))
    scene = walk.models("mari3").scene
    soft = Perturbation(sole_timeconst_s=0.05).apply(scene)
    for name in ("floor", "left_foot_collision", "right_foot_collision"):
        assert tuple(soft.geom(name).solref) == (0.05, 1.0)
    assert Perturbation().apply(scene) is scene
    with pytest.raises(ConfigError, match=r"perturb.sole_timeconst_s=0.001 is out of range"):
        Perturbation(sole_timeconst_s=0.001)
    # The hardware profile sets the soles itself: the two together are refused.
    hardware = Config().replace(gait={"steps": 2}, simulation={"profile": "hardware"})
    with pytest.raises(ConfigError, match=r"sole_timeconst_s=0.05 with \[simulation\] profile"):
        walk.simulate(planned.pattern, config=hardware, perturb=Perturbation(sole_timeconst_s=0.05))


@pytest.mark.slow
def test_a_soft_sole_rocks_the_robot_and_sweeps_the_cop_further() -> None:
    config = Config().replace(gait={"steps": 8})
    planned = walk.plan(config)
    stiff, _ = walk.simulate(planned.pattern, config=config)
    soft, _ = walk.simulate(planned.pattern, config=config,
                            perturb=Perturbation(sole_timeconst_s=0.05))  # fmt: skip
    a, b = stiff.metrics(), soft.metrics()
    assert not a["fell"] and not b["fell"]
    assert b["torso_roll_pp_deg"] > 4 * a["torso_roll_pp_deg"]
    assert b["cop_sweep_lateral_m"] > 1.5 * a["cop_sweep_lateral_m"] > 0.05


def test_a_sensor_delay_reaches_the_stabilizer_and_nothing_else() -> None:
    config = Config().replace(gait={"steps": 3})
    stabilized = config.replace(stabilizer={"type": "dcm"})
    planned = walk.plan(config)
    late = Perturbation(sensor_delay_ticks=8)
    open_loop = [walk.simulate(planned.pattern, config=config, perturb=p)[0] for p in (None, late)]
    np.testing.assert_array_equal(open_loop[0].qpos, open_loop[1].qpos)
    closed = [walk.simulate(planned.pattern, config=stabilized, perturb=p)[0] for p in (None, late)]
    assert not np.array_equal(closed[0].qpos, closed[1].qpos)
    assert closed[1].meta["profile"] == "ideal"
    with pytest.raises(ConfigError, match=r"perturb.sensor_delay_ticks=1.5 must be an integer"):
        Perturbation(sensor_delay_ticks=1.5)  # type: ignore[arg-type]


def test_backlash_lets_the_joints_wander_in_the_gap_and_no_further() -> None:
    from ezr.sim.profile import backlash_ctrl

    q = np.array([0.0, 0.1, -0.2])
    target = q + np.array([0.004, -0.001, -0.01])
    np.testing.assert_allclose(backlash_ctrl(target, q, 0.002), q + np.array([0.002, 0.0, -0.008]))
    np.testing.assert_array_equal(backlash_ctrl(target, q, 0.0), target)
    # A walk through 0.5° of backlash in every joint tracks its plan less well, and the
    # zero-backlash perturbation changes nothing.
    config = Config().replace(gait={"steps": 3})
    planned = walk.plan(config)
    exact, _ = walk.simulate(planned.pattern, config=config)
    same, _ = walk.simulate(planned.pattern, config=config, perturb=Perturbation(backlash_rad=0.0))
    loose, _ = walk.simulate(planned.pattern, config=config,
                             perturb=Perturbation(backlash_rad=np.radians(0.5)))  # fmt: skip
    np.testing.assert_array_equal(exact.qpos, same.qpos)
    assert loose.metrics()["com_rms_error_m"] > exact.metrics()["com_rms_error_m"]
    with pytest.raises(ConfigError, match=r"perturb.backlash_rad=0.5 is out of range"):
        Perturbation(backlash_rad=0.5)
