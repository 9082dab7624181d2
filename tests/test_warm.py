"""Kernels compiled beside a command on a cold numba cache (ezr.warm), and the
figure worker's backlog shared with this process."""

import multiprocessing
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from ezr import robots, warm
from ezr.pipeline import plan_one_pass
from ezr.report import side_by_side
from ezr.report.side_by_side import FigureWorker
from ezr.warm import KernelsBeside, cache_is_cold, stabilized_after_open_loop

_CHILD = """
import sys
from ezr.warm import cache_is_cold, stabilizer_is_cold, warm_ik
before = cache_is_cold()
warm_ik(sys.argv[1])
print(before, cache_is_cold(), stabilizer_is_cold())
"""


def test_a_plan_leaves_the_cache_warm():
    plan_one_pass(robots.config("mari3").replace(gait={"steps": 2}))
    assert not cache_is_cold()


@pytest.mark.slow
def test_an_empty_cache_is_cold_and_warming_compiles_the_ik_into_it(tmp_path: Path):
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)}
    out = subprocess.run([sys.executable, "-c", _CHILD, "mari3"], env=env, check=True,
                         capture_output=True, text=True).stdout.split()  # fmt: skip
    assert out == ["True", "True", "True"]  # nor the planner's or stabilizer's kernels
    index = list(tmp_path.rglob("ik_kernel._solve_series-*.nbi"))
    assert index, "the IK's series solve is not in the cache"
    assert not list(tmp_path.rglob("dynamics_kernel.*.nbi"))


def test_nothing_is_compiled_beside_a_warm_cache_or_a_multibody_plan():
    def planned(_):
        return None

    with FigureWorker() as worker:
        for mode in ("euler", "multibody"):
            config = robots.config("mari3").replace(planner={"iamr_mode": mode})
            assert KernelsBeside(worker).around_first_plan(config, planned) is planned
        assert worker.wait() == []


def test_warming_the_stabilizer_walks_its_config_closed_loop_for_two_steps(monkeypatch):
    import ezr.walk as walk

    seen = []

    def simulate(pattern, config, **kwargs):
        seen.append((pattern.meta["steps"], pattern.meta["iamr_mode"], config.stabilizer.type))

    monkeypatch.setattr(walk, "simulate", simulate)
    config = robots.config("mari3").replace(stabilizer={"type": "dcm"}, gait={"steps": 10})
    warm.warm_stabilizer(config.replace(planner={"iamr_mode": "zero"}))
    assert seen == [(2, "zero", "dcm")]


def test_only_a_stabilized_run_after_open_loop_ones_is_compiled_beside():
    config = robots.config("mari3")
    dcm = config.replace(stabilizer={"type": "dcm"})
    assert stabilized_after_open_loop([config, config, dcm]) is dcm
    assert stabilized_after_open_loop([dcm, dcm]) is None  # the first run needs it at once
    assert stabilized_after_open_loop([config, config]) is None
    assert stabilized_after_open_loop([]) is None


def _slow(k: int) -> tuple[int, int]:
    time.sleep(0.2)
    return k, os.getpid()


_BESIDE = side_by_side._cpus() >= 2 and "fork" in multiprocessing.get_all_start_methods()


@pytest.mark.skipif(not _BESIDE, reason="no worker: one CPU or no fork")
def test_waiting_takes_the_jobs_the_worker_has_not_started_from_the_back():
    with FigureWorker() as worker:
        worker.wait()  # the worker's start
        for k in range(6):
            worker.submit(_slow, k, draws=False)
        results = worker.wait()
    assert [k for k, _ in results] == list(range(6))
    where = [pid == os.getpid() for _, pid in results]
    assert not where[0] and where[-1]  # the first in the worker, the last here
    assert where == sorted(where)  # the worker's from the front, this process's from the back


_DRAWS_CHILD = """
import os, sys, time
from ezr.report.side_by_side import FigureWorker

def job(k):
    time.sleep(0.1)
    return os.getpid()

with FigureWorker() as worker:
    worker.wait()  # the worker's start
    for k, kind in enumerate(sys.argv[1]):  # "d" a figure, "f" a data file
        worker.submit(job, k, draws=kind == "d")
    pids = worker.wait()
print("matplotlib" in sys.modules, "".join("h" if pid == os.getpid() else "w" for pid in pids))
"""


def _where(jobs: str) -> str:
    """Where each of ``jobs`` ran ("w" the worker, "h" here): "d" a figure, "f" a file."""
    done = subprocess.run([sys.executable, "-c", _DRAWS_CHILD, jobs],
                          capture_output=True, text=True, check=True)  # fmt: skip
    mpl, where = done.stdout.split()
    assert mpl == "False"
    return where


@pytest.mark.skipif(not _BESIDE, reason="no worker: one CPU or no fork")
def test_a_process_without_matplotlib_takes_figures_only_from_a_backlog_worth_its_import():
    assert side_by_side.BACKLOG_WORTH_IMPORT == 3
    assert _where("ddf") == "wwh"  # two figures: the worker's; the file here
    where = _where("d" * 8 + "f")  # eight: both draw them
    assert (
        where.startswith("w")
        and where.endswith("hh")
        and where == "".join(sorted(where, reverse=True))
    )


@pytest.mark.skipif(not _BESIDE, reason="no worker: one CPU or no fork")
def test_the_worker_draws_before_it_writes_a_file_this_process_can_write():
    # Queued behind a figure, a file waits for a worker with nothing to draw; this
    # process, waiting, writes it while the worker draws the figure queued after it.
    assert _where("dfd") == "whw"


_PARENT = os.getpid()


def _dies_beside(k: int) -> tuple[int, int]:
    """A job that kills the worker's process (and runs anywhere else)."""
    if os.getpid() != _PARENT:
        os._exit(1)
    return k, os.getpid()


@pytest.mark.skipif(not _BESIDE, reason="no worker: one CPU or no fork")
def test_the_jobs_of_a_worker_that_died_are_run_here():
    with FigureWorker() as worker:
        worker.submit(_slow, 0)
        worker.submit(_dies_beside, 1)
        for k in (2, 3, 4):
            worker.submit(_slow, k, draws=k != 4)
        time.sleep(1.5)  # the worker's start, job 0, and its death at job 1
        results = worker.wait()
    assert [k for k, _ in results] == [0, 1, 2, 3, 4]
    assert results[0][1] != os.getpid()  # the worker's, before it died
    assert all(pid == os.getpid() for _, pid in results[1:])
