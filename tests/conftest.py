import os

import pytest
from hypothesis import HealthCheck, settings

os.environ.setdefault("MUJOCO_GL", "egl")

# Property-based tests: a short, reproducible run in `make test`; `--hypothesis-profile=long`
# for a real search (5,000 examples per test).
settings.register_profile(
    "default",
    max_examples=40,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.register_profile(
    "long", max_examples=5000, deadline=None, suppress_health_check=[HealthCheck.too_slow]
)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "default"))


@pytest.fixture(scope="session")
def default_config():
    from ezr.params import Config

    return Config()


@pytest.fixture(scope="session")
def patterns(default_config):
    """One 4-step plan per IAMR mode (planner only, no IK)."""
    from ezr import plan
    from ezr.params import IAMR_MODES

    return {
        mode: plan(default_config.replace(gait={"steps": 4}, planner={"iamr_mode": mode}))
        for mode in IAMR_MODES
    }


@pytest.fixture(scope="session")
def rising_patterns(default_config):
    """The same plans with the CoM rising 3 cm over each support foot (``stance_rise``)."""
    from ezr import plan
    from ezr.params import IAMR_MODES

    gait = {"steps": 4, "com_height_profile": "stance_rise", "com_rise_m": 0.03}
    return {
        mode: plan(default_config.replace(gait=gait, planner={"iamr_mode": mode}))
        for mode in IAMR_MODES
    }


@pytest.fixture(scope="session")
def heel_to_toe_patterns(default_config):
    """The same plans with the ZMP moving 8 cm heel to toe through each single support."""
    from ezr import plan
    from ezr.params import IAMR_MODES

    gait = {"steps": 4, "zmp_x_m": 0.02, "zmp_travel_m": 0.08}
    return {
        mode: plan(default_config.replace(gait=gait, planner={"iamr_mode": mode}))
        for mode in IAMR_MODES
    }
