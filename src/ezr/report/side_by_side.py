"""Figures written two at a time: matplotlib work in a forked process beside this one.

A walk's figures are independent files, each a few tenths of a second of matplotlib: with
two CPUs, :func:`write_side_by_side` gives some of them to one forked worker while this
process writes the rest (MuJoCo rendering stays here). Where there is no ``fork`` or one
CPU, or the worker cannot run, everything is written here, one after the other. The files
are the same either way.
"""

from __future__ import annotations

import multiprocessing
import os
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from typing import Any

__all__ = ["write_side_by_side"]

#: A figure to write: a module-level function and its arguments (picklable).
Job = tuple[Callable[..., Any], tuple[Any, ...]]


def _cpus() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def _run(jobs: Sequence[Job]) -> list[Any]:
    return [fn(*args) for fn, args in jobs]


def write_side_by_side(here: Sequence[Job], beside: Sequence[Job]) -> list[Any]:
    """Run ``beside`` in a forked worker while ``here`` runs in this process.

    Returns:
        The jobs' results, ``here``'s then ``beside``'s.

    Raises:
        Exception: whatever a job raised (a worker's exception is raised here).
    """
    if not beside or _cpus() < 2 or "fork" not in multiprocessing.get_all_start_methods():
        return _run([*here, *beside])
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot  # imported once, before the fork, for both

    with ProcessPoolExecutor(max_workers=1, mp_context=multiprocessing.get_context("fork")) as pool:
        future = pool.submit(_run, list(beside))
        done_here = _run(here)
        try:
            done_beside = future.result()
        except BrokenProcessPool:  # the worker died (not a job's exception): write here
            done_beside = _run(beside)
    return [*done_here, *done_beside]
