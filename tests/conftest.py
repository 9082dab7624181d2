import os

import pytest

os.environ.setdefault("MUJOCO_GL", "egl")


@pytest.fixture(scope="session")
def default_config():
    from ezr.params import Config

    return Config()


@pytest.fixture(scope="session")
def patterns(default_config):
    """One 4-step plan per IAMR mode (planner only, no IK)."""
    from ezr.params import IAMR_MODES
    from ezr.planner import plan

    return {
        mode: plan(default_config.replace(gait={"steps": 4}, planner={"iamr_mode": mode}))
        for mode in IAMR_MODES
    }
