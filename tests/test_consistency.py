"""The multibody-consistent plan: IAMR input, the iteration, its targets and its walk."""

import itertools

import numpy as np
import pytest

from ezr.consistency import plan_multibody
from ezr.errors import ConvergenceError
from ezr.params import Config
from ezr.pattern import SUPPORT_DOUBLE
from ezr.pipeline import multibody_check, support_margin
from ezr.planning.single_support import integrate_single_support, solve_single_support
from ezr.robots.model import load_model

#: Targets of the multibody check in single support [m].
RMS_TARGET_M = 2e-3
MAX_TARGET_M = 5e-3
#: Smallest margin of the multibody ZMP inside the two-foot polygon in double support [m].
DS_MARGIN_TARGET_M = 0.010
EQUIVALENCE_TOL_M = 1e-9

INITIAL = [0.0, 0.05, 0.4, -0.1]
ZMP = [0.045, 0.02]


@pytest.fixture(scope="module")
def model():
    return load_model()


@pytest.fixture(scope="module")
def short_walk(model):
    return plan_multibody(Config().replace(gait={"steps": 3}), model)


def _mode(config, mode):
    return config.replace(planner={"iamr_mode": mode})


def test_iamr_input_equal_to_euler_reproduces_euler_mode(default_config):
    euler = integrate_single_support(_mode(default_config, "euler"), INITIAL, ZMP)
    fed = integrate_single_support(
        _mode(default_config, "multibody"), INITIAL, ZMP, iamr_input=euler.iamr[:, :2]
    )
    assert np.abs(euler.iamr[:, 1]).max() > 1.0  # a real IAMR, not a trivial one
    assert np.max(np.abs(fed.com_support - euler.com_support)) < EQUIVALENCE_TOL_M
    # Through the boundary-value solver too (down to its tolerance).
    args = ([0.0, 0.06], [0.09, 0.06], ZMP, [0.28, -0.12])
    a = solve_single_support(_mode(default_config, "euler"), *args)
    b = solve_single_support(_mode(default_config, "multibody"), *args, a.iamr[:, :2])
    assert np.max(np.abs(a.com_support[:, 0] - b.com_support[:, 0])) < 10 * EQUIVALENCE_TOL_M


def test_zero_iamr_input_is_zero_mode(default_config):
    zero = integrate_single_support(_mode(default_config, "zero"), INITIAL, ZMP)
    fed = integrate_single_support(
        _mode(default_config, "multibody"), INITIAL, ZMP, iamr_input=np.zeros((401, 2))
    )
    np.testing.assert_array_equal(fed.com_support, zero.com_support)


def test_iamr_input_of_the_wrong_shape_is_refused(default_config):
    with pytest.raises(ValueError, match=r"iamr_input must be finite of shape \(401, 2\)"):
        integrate_single_support(default_config, INITIAL, ZMP, iamr_input=np.zeros((400, 2)))


def test_short_walk_meets_the_multibody_targets(short_walk, model):
    pattern = short_walk.pattern
    _, metrics = multibody_check(pattern, model)  # MuJoCo's inverse dynamics, independent
    assert metrics["iamr_mode"] == "multibody"
    assert max(metrics["rms_x_m"], metrics["rms_y_m"]) < RMS_TARGET_M
    assert max(metrics["max_x_m"], metrics["max_y_m"]) < MAX_TARGET_M
    assert metrics["double_support_margin_min_m"] > DS_MARGIN_TARGET_M
    assert metrics["iterations"] == len(short_walk.passes)
    # The planner's IAMR is the robot's.
    assert min(metrics["iamr_correlation"]) > 0.999


def test_iteration_error_decreases_pass_by_pass(short_walk):
    passes = short_walk.passes
    assert len(passes) >= 3
    changes = [p["iamr_change_m"] for p in passes]
    assert all(b < a for a, b in itertools.pairwise(changes)), changes
    assert changes[-1] <= Config().planner.multibody_tol_m
    # The first pass is the LIPM (no IAMR): the error the iteration removes.
    assert passes[0]["rms_x_m"] > 10 * passes[-1]["rms_x_m"]
    assert short_walk.pattern.meta["multibody"]["history"] == passes


def test_plain_fixed_point_converges_too(model):
    config = Config().replace(gait={"steps": 2}, planner={"multibody_anderson_depth": 0})
    plain = plan_multibody(config, model)
    accelerated = plan_multibody(config.replace(planner={"multibody_anderson_depth": 2}), model)
    assert len(plain.passes) >= len(accelerated.passes)
    np.testing.assert_allclose(plain.pattern.com_pos, accelerated.pattern.com_pos, atol=2e-5)


def test_too_few_passes_raise_naming_the_parameter(model):
    config = Config().replace(gait={"steps": 2}, planner={"multibody_max_iter": 2})
    with pytest.raises(ConvergenceError, match=r"multibody_max_iter.*multibody_tol_m"):
        plan_multibody(config, model)


def test_double_support_zmp_reference_is_the_fitted_path(short_walk):
    pattern = short_walk.pattern
    double = pattern.support == SUPPORT_DOUBLE
    margin = support_margin(pattern, pattern.zmp_ref)
    assert margin[double].min() > DS_MARGIN_TARGET_M
    assert np.all(pattern.iamr[double] != 0.0)  # the robot's L̇, carried through


@pytest.mark.parametrize(("stride", "t_ss", "t_ds"), [(0.16, 0.3, 0.1), (0.16, 0.5, 0.2)])
def test_fast_gaits_meet_the_targets(model, stride, t_ss, t_ds):
    config = Config().replace(
        gait={"steps": 3, "stride_m": stride, "single_support_s": t_ss, "double_support_s": t_ds}
    )
    _, metrics = multibody_check(plan_multibody(config, model).pattern, model)
    assert max(metrics["rms_x_m"], metrics["rms_y_m"]) < RMS_TARGET_M
    assert max(metrics["max_x_m"], metrics["max_y_m"]) < MAX_TARGET_M
    assert metrics["double_support_margin_min_m"] > DS_MARGIN_TARGET_M


def test_deterministic(model):
    config = Config().replace(gait={"steps": 2})
    a, b = plan_multibody(config, model), plan_multibody(config, model)
    np.testing.assert_array_equal(a.pattern.q, b.pattern.q)
    assert a.passes == b.passes


@pytest.mark.slow
def test_short_multibody_walk_does_not_fall_in_closed_loop(short_walk):
    from ezr.sim.simulate import simulate

    result = simulate(short_walk.pattern)
    metrics = result.metrics()
    assert not metrics["fell"]
    assert metrics["iamr_mode"] == "multibody"
    assert metrics["foot_tilt_max_deg"] < 2.0


def test_a_warm_start_and_judged_rows_converge_where_they_are_judged(model, short_walk):
    """From its own L̇ the iteration stops at once; judged over its first half, from an L̇
    a fifth off after it (as a replan has its last plan's), it converges there (the
    robot's L̇ recomputed along its motion) in fewer passes than from rest, while the
    rows after it are not held to the tolerance."""
    from ezr.robots.centroidal import Centroidal

    config = Config().replace(gait={"steps": 3})
    pattern = short_walk.pattern
    own = np.asarray(pattern.iamr[:, :2])
    again = plan_multibody(config, model, iamr_start=own)
    assert len(again.passes) == 1
    np.testing.assert_allclose(again.pattern.com_pos, pattern.com_pos, atol=1e-6)

    n, judged = len(pattern), len(pattern) // 2
    start = own.copy()
    start[judged:] *= 0.8
    weight = config.robot.mass_kg * config.planner.gravity_mps2
    tol = config.planner.multibody_tol_m
    result = plan_multibody(config, model, iamr_start=start, judged=judged)
    assert len(result.passes) < len(short_walk.passes)
    p = result.pattern
    lq = Centroidal(model).evaluate(p.t, np.hstack([p.base_pos, p.base_quat, p.q])).angmom_rate
    change = np.abs(lq[:, :2] - p.iamr[:, :2]).max(axis=1) / weight
    assert change[:judged].max() <= tol < change[judged:].max()
    with pytest.raises(ValueError, match=r"iamr_start has shape \(5, 2\)"):
        plan_multibody(config, model, iamr_start=np.zeros((5, 2)))
    assert n > judged
