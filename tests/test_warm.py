"""The IK's kernels compiled beside the planner's on a cold numba cache (ezr.robots.warm)."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

from ezr import robots
from ezr.pipeline import plan_one_pass
from ezr.report.side_by_side import FigureWorker
from ezr.robots.warm import cache_is_cold

_CHILD = """
import sys
from ezr.robots.warm import cache_is_cold, warm_ik
before = cache_is_cold()
warm_ik(sys.argv[1])
print(before, cache_is_cold())
"""


def test_a_plan_leaves_the_cache_warm():
    plan_one_pass(robots.config("mari3").replace(gait={"steps": 2}))
    assert not cache_is_cold()


@pytest.mark.slow
def test_an_empty_cache_is_cold_and_warming_compiles_the_ik_into_it(tmp_path: Path):
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)}
    out = subprocess.run([sys.executable, "-c", _CHILD, "mari3"], env=env, check=True,
                         capture_output=True, text=True).stdout.split()  # fmt: skip
    assert out == ["True", "True"]  # the planner's kernels are not compiled by it
    index = list(tmp_path.rglob("ik_kernel._solve_series-*.nbi"))
    assert index, "the IK's series solve is not in the cache"
    assert not list(tmp_path.rglob("dynamics_kernel.*.nbi"))


def test_nothing_is_compiled_beside_a_warm_cache_or_a_multibody_plan():
    def planned(_):
        return None

    with FigureWorker() as worker:
        for mode in ("euler", "multibody"):
            config = robots.config("mari3").replace(planner={"iamr_mode": mode})
            assert worker.ik_compiled_beside(config, planned) is planned
        assert worker.wait() == []
