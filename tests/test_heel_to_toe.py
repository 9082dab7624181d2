"""A ZMP reference that moves heel to toe through single support."""

import numpy as np
import pytest

from ezr.errors import ConfigError
from ezr.params import Config

HEEL_TO_TOE = {"zmp_x_m": 0.02, "zmp_travel_m": 0.08}


def _singles(pattern):
    for phase in (ph for ph in pattern.phases if ph["kind"] == "single"):
        i0, i1 = (round(phase[k] / pattern.dt) for k in ("t_start", "t_end"))
        yield np.arange(i0, i1), phase


def test_the_reference_moves_heel_to_toe_at_a_constant_rate(heel_to_toe_patterns):
    p = heel_to_toe_patterns["euler"]
    for idx, phase in _singles(p):
        local = p.zmp_ref[idx] - np.asarray(phase["sole_center"])[:2]
        s = np.arange(idx.size) / idx.size
        np.testing.assert_allclose(local[:, 0], 0.02 + 0.08 * (s - 0.5), atol=1e-12)
        np.testing.assert_allclose(local[:, 1], local[0, 1], atol=1e-12)


def test_zero_mode_follows_the_moving_reference_as_a_point_mass(heel_to_toe_patterns):
    p = heel_to_toe_patterns["zero"]
    single = p.support != 0
    zmp = p.com_pos[:, :2] - p.com_pos[:, 2:3] / p.meta["gravity"] * p.com_acc[:, :2]
    assert np.max(np.abs(zmp[single] - p.zmp_ref[single])) < 1e-6


def test_the_whole_robots_zmp_follows_the_moving_reference():
    # Independent inverse dynamics (MuJoCo's) of the multibody plan.
    from ezr.pipeline import plan_and_check

    cfg = Config().replace(gait={"steps": 3, **HEEL_TO_TOE}, planner={"iamr_mode": "multibody"})
    pattern, results = plan_and_check(cfg, ["multibody"])
    assert results["multibody"]["rms_x_m"] < 1e-4
    assert results["multibody"]["rms_y_m"] < 1e-4
    single = pattern.support != 0
    assert np.ptp(pattern.zmp_ref[single, 0]) > 0.2  # it moves, and the walk goes on


def test_the_double_supports_path_runs_from_toe_to_heel(heel_to_toe_patterns):
    # In multibody mode every double support fits its ZMP to the path from where the
    # last single support's left it (its toe side) to where the next one's starts.
    p = heel_to_toe_patterns["multibody"]
    joins = [round(ph["t_start"] / p.dt) for ph in p.phases[1:]]
    for i in joins:
        assert np.max(np.abs(p.zmp_ref[i] - p.zmp_ref[i - 1])) < 3e-3, i


def test_a_travel_past_the_sole_is_refused():
    with pytest.raises(ConfigError, match=r"zmp_travel_m=0.2 takes the ZMP outside the foot"):
        Config().replace(gait={"zmp_travel_m": 0.2})
