"""What "clean" means: a walk that did not fall and walked the way it was planned."""

import re

import pytest

from ezr.sim.verdict import (
    CLEAN_AIRBORNE_S,
    CLEAN_SLIP_M,
    not_clean,
)

CLEAN = {
    "fell": False,
    "foot_tilt_max_deg": 0.5,
    "airborne_s": 0.0,
    "slip_max_m": 0.0015,
    "distance_m": 0.395,
    "planned_distance_m": 0.40,
}


def test_a_walk_as_planned_is_clean():
    assert not_clean(CLEAN) is None


@pytest.mark.parametrize(
    ("change", "match"),
    [
        ({"fell": True, "fall_time_s": 2.1}, r"fell at t=2.1 s"),
        ({"foot_tilt_max_deg": 4.0}, r"support foot tilted 4.00° > 2°"),
        ({"airborne_s": CLEAN_AIRBORNE_S + 0.2}, r"both feet off the floor for 0.250 s"),
        ({"slip_max_m": CLEAN_SLIP_M * 4}, r"a planted foot slid 80.0 mm > 20 mm"),
        # The friction-0.001 walk: it slid in place, 2 cm walked of the plan's 24 cm.
        ({"distance_m": 0.019, "planned_distance_m": 0.24}, r"walked 0.019 m of .* 0.240 m"),
        ({"distance_m": 0.6}, r"walked 0.600 m of the plan's 0.400 m"),
    ],
)
def test_each_bound_makes_a_walk_not_clean_and_says_why(change, match):
    reason = not_clean({**CLEAN, **change})
    assert reason is not None
    assert re.search(match, reason), reason


def test_stepping_in_place_is_judged_on_the_absolute_bound():
    in_place = {**CLEAN, "distance_m": 0.015, "planned_distance_m": 0.0}
    assert not_clean(in_place) is None  # within 2 cm of a plan of no travel
    assert not_clean({**in_place, "distance_m": 0.05}) is not None


def test_the_tilt_limit_is_the_sweeps():
    assert not_clean({**CLEAN, "foot_tilt_max_deg": 3.0}, tilt_limit_deg=5.0) is None
