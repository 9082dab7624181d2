"""Figures written two at a time: matplotlib work in a forked process beside this one.

A walk's figures are independent files, each a few tenths of a second of matplotlib: with
two CPUs, a :class:`FigureWorker` writes some of them in a forked process while this one
writes the rest (MuJoCo rendering stays here). A worker started before slow work that
draws nothing (planning a walk) imports matplotlib and draws a small figure during that
work rather than after it (``ezr plan`` forks it before the planner's numba imports).
Waiting for the worker, this process takes the jobs it has not started from the back of
its queue, so that a backlog is written by both. The worker also runs jobs that only fill
numba's cache on a first run (:meth:`FigureWorker.compile`, :mod:`ezr.warm`). Where there
is no ``fork`` or one CPU, or the worker cannot run, everything is written here, one after
the other. The files are the same either way.
"""

from __future__ import annotations

import functools
import multiprocessing
import os
import sys
import threading
from collections.abc import Callable, Sequence
from concurrent.futures import CancelledError, Future, ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from types import TracebackType
from typing import TYPE_CHECKING, Any

from ezr.sim.gl import context_made

if TYPE_CHECKING:
    from ezr.report.plots import Layout

__all__ = ["FigureWorker", "Job", "write_side_by_side"]

#: A figure to write: a module-level function and its arguments (picklable).
Job = tuple[Callable[..., Any], tuple[Any, ...]]

#: The backlog of figures (jobs not started) for which this process, without matplotlib,
#: imports it to draw some of them: the import costs it 0.35 s, one to five of the
#: worker's figures (0.07-0.3 s each). ``ezr plan`` leaves two at most (its 2-step plan:
#: 0.08 s sooner without taking them), ``ezr demo`` fifteen (2 s later without).
BACKLOG_WORTH_IMPORT = 3

#: Jobs handed to the worker's process beyond the one it runs, so that it never waits for
#: its next job; a job handed can no longer be taken here, so the rest are held back.
_AHEAD = 1


def _cpus() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def _run(jobs: Sequence[Job]) -> list[Any]:
    return [fn(*args) for fn, args in jobs]


def _import_matplotlib() -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.backends.backend_agg
    import matplotlib.figure


def _fork() -> None:
    """The first job of a worker that is not warmed up: it only makes the fork happen."""


def _warm_up(layouts: Sequence[Layout] = ()) -> None:
    """Import what a figure needs and draw a small one (fonts loaded, caches filled).

    Then the figures of ``layouts`` are made ahead of their data
    (:func:`ezr.report.plots.prepare_figures`).
    """
    import io

    import matplotlib

    from ezr.report.plots import new_figure, prepare_figures

    matplotlib.use("Agg")
    fig, ax = new_figure(figsize=(2.0, 1.0))
    ax.plot([0.0, 1.0], [0.0, 1.0], label="x [m]")
    ax.legend(loc="upper left", fontsize=8)
    ax.set_title("t [s]", y=1.0)
    fig.savefig(io.BytesIO(), format="png", dpi=30)
    prepare_figures(layouts)


class FigureWorker:
    """One forked process, matplotlib imported, that writes figures beside this one.

    The fork happens when the worker is made; use it as a context manager so that it ends
    with the work. With one CPU or no ``fork``, every job runs here. ``warm``: import
    matplotlib and draw a small figure in the worker at once (for work that will draw),
    then make the figures of ``layouts`` ahead of their data (those the work will draw,
    :func:`ezr.report.plots.prepare_figures`).
    """

    def __init__(self, warm: bool = True, layouts: Sequence[Layout] = ()) -> None:
        self._pool: ProcessPoolExecutor | None = None
        self._done: list[Any] = []
        self._queued: list[tuple[Job, Future[Any]]] = []
        self._compiling: set[Future[Any]] = set()  # jobs of compile()
        self._drawing: set[Future[Any]] = set()  # jobs that draw with matplotlib
        # The jobs not handed to the pool yet (this process may take them), and those
        # handed and not done; the pool's thread ends a job, under the lock.
        self._lock = threading.RLock()
        self._held: list[tuple[Job, Future[Any]]] = []
        self._in_pool = 0
        if _cpus() >= 2 and "fork" in multiprocessing.get_all_start_methods():
            context = multiprocessing.get_context("fork")
            self._pool = ProcessPoolExecutor(max_workers=1, mp_context=context)
            with self._lock:  # forks now
                self._hand((_warm_up, (layouts,)) if warm else (_fork, ()), None)
        self._renders = self._pool is not None and not context_made()

    def _hand(self, job: Job, ours: Future[Any] | None) -> None:
        """Give ``job`` to the pool, the lock held; ``ours`` (if any) gets its outcome."""
        fn, args = job
        theirs = None
        if self._pool is not None:
            try:
                theirs = self._pool.submit(fn, *args)
            except (RuntimeError, BrokenProcessPool):  # shut down, or dead
                pass
        if theirs is None:
            if ours is not None:  # run here by wait()
                ours.set_exception(BrokenProcessPool("the figure worker has ended"))
            return
        self._in_pool += 1
        theirs.add_done_callback(functools.partial(self._ended, ours))

    def _ended(self, ours: Future[Any] | None, theirs: Future[Any]) -> None:
        """A job handed to the pool is done: its outcome to ``ours``, the next job handed."""
        if ours is not None:
            if theirs.cancelled():  # the worker closed before it
                ours.set_exception(CancelledError())
            elif theirs.exception() is not None:
                ours.set_exception(theirs.exception())
            else:
                ours.set_result(theirs.result())
        with self._lock:
            self._in_pool -= 1
            self._feed()

    def _feed(self) -> None:
        """Hand held jobs to the pool, the lock held: figures first, files when it is idle.

        Only the worker draws without importing matplotlib, so figures (and compilations)
        go first, :data:`_AHEAD` of them waiting there; a data file is handed only to an
        idle worker, so that this process, once its own work is done, writes those left.
        """
        while self._pool is not None and self._held:
            first = (k for k, (_, f) in enumerate(self._held)
                     if f in self._drawing or f in self._compiling)  # fmt: skip
            k = next(first, None)
            if self._in_pool > (_AHEAD if k is not None else 0):
                return
            job, ours = self._held.pop(0 if k is None else k)
            if ours.set_running_or_notify_cancel():
                self._hand(job, ours)

    def __enter__(self) -> FigureWorker:
        return self

    def __exit__(
        self,
        kind: type[BaseException] | None,
        value: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        self.close()

    def close(self) -> None:
        """End the worker: a job still queued is dropped, a running one finishes."""
        self._queued = []
        with self._lock:
            self._held, pool, self._pool = [], self._pool, None
        if pool is not None:
            pool.shutdown(wait=True, cancel_futures=True)

    def submit(self, fn: Callable[..., Any], *args: Any, draws: bool = True) -> Future[Any] | None:
        """Queue ``fn(*args)`` in the worker (run here at once without one).

        Args:
            fn: a module-level function (picklable).
            *args: its arguments (picklable).
            draws: whether the job draws with matplotlib. :meth:`wait` takes such a job
                here only where this process has imported matplotlib itself or the
                backlog is worth the import (:data:`BACKLOG_WORTH_IMPORT`): the worker
                imported it at its start.

        Returns:
            The job's future in the worker, None where it ran here.
        """
        return self._queue((fn, args), draws, compiles=False)

    def _queue(self, job: Job, draws: bool, compiles: bool) -> Future[Any] | None:
        """Queue ``job`` (:meth:`submit`, :meth:`compile`); its future, None if run here."""
        if self._pool is None:
            fn, args = job
            self._done.append(fn(*args))
            return None
        future: Future[Any] = Future()
        self._queued.append((job, future))
        if draws:
            self._drawing.add(future)
        if compiles:
            self._compiling.add(future)
        with self._lock:
            self._held.append((job, future))
            self._feed()
        return future

    @property
    def renders(self) -> bool:
        """Whether jobs that render (OpenGL) may run in the worker.

        Only where it was forked before this process made a context (:mod:`ezr.sim.gl`).
        """
        return self._renders

    @property
    def beside(self) -> bool:
        """Whether the jobs run in a worker process (two CPUs and ``fork``)."""
        return self._pool is not None

    def compile(self, fn: Callable[..., Any], *args: Any) -> Future[Any] | None:
        """Queue a job that only fills numba's cache, in the worker (None without one).

        It is worth its time only beside other work: :meth:`wait` drops it if the worker
        has not started it, and runs it nowhere if the worker died.
        """
        if self._pool is None:
            return None
        return self._queue((fn, args), draws=False, compiles=True)

    @staticmethod
    def finished(future: Future[Any]) -> None:
        """Wait for a job of :meth:`compile`; one the worker died in is not run here."""
        try:
            future.result()
        except BrokenProcessPool:
            pass

    def wait(self) -> list[Any]:
        """Wait for every job submitted so far; their results, in submission order.

        While the worker takes its queue from the front, this process takes the jobs it has
        not started from the back, so that both draw a backlog (one of figures only once it is
        worth importing matplotlib here: :meth:`submit`); a compilation not yet
        started is dropped (it is worth its time only beside other work). A job the worker
        could not run (it died) is run here.

        Raises:
            Exception: whatever a job raised (a worker's exception is raised here).
        """
        done, queued = self._done, self._queued
        self._done, self._queued = [], []
        results: list[Any] = [None] * len(queued)
        where = {future: k for k, (_, future) in enumerate(queued)}
        taken_here: set[int] = set()
        with self._lock:
            backlog = sum(1 for _, f in self._held if f in self._drawing)
        draws_here = (
            "matplotlib.backends.backend_agg" in sys.modules or backlog >= BACKLOG_WORTH_IMPORT
        )
        while True:
            with self._lock:  # the last held job this process may take
                ours = [k for k, (_, f) in enumerate(self._held)
                        if draws_here or f not in self._drawing]  # fmt: skip
                if not ours:
                    break
                (fn, args), future = self._held.pop(ours[-1])
            future.cancel()  # never started: the worker will not see it
            k = where[future]
            taken_here.add(k)
            if future not in self._compiling:
                results[k] = fn(*args)
        for k, ((fn, args), future) in enumerate(queued):
            if k in taken_here:
                continue
            try:
                results[k] = future.result()
            except BrokenProcessPool:  # the worker died (not a job's exception): run here
                self._pool = None
                results[k] = None if future in self._compiling else fn(*args)
        self._compiling.clear()
        self._drawing.clear()
        return done + results

    def run(self, here: Sequence[Job], beside: Sequence[Job]) -> list[Any]:
        """Run ``beside`` in the worker while ``here`` runs in this process.

        Call it on a worker with nothing queued: it waits for every job submitted.

        Returns:
            The jobs' results, ``here``'s then ``beside``'s.

        Raises:
            Exception: whatever a job raised (a worker's exception is raised here).
        """
        if self._pool is None:
            return _run([*here, *beside])
        for fn, args in beside:
            self.submit(fn, *args)
        done_here = _run(here)
        return [*done_here, *self.wait()]


def write_side_by_side(here: Sequence[Job], beside: Sequence[Job]) -> list[Any]:
    """Run ``beside`` in a forked worker while ``here`` runs in this process.

    The worker is started for these jobs, matplotlib imported before its fork (for both
    processes); with no ``beside`` jobs nothing is forked.

    Returns:
        The jobs' results, ``here``'s then ``beside``'s.

    Raises:
        Exception: whatever a job raised (a worker's exception is raised here).
    """
    if not beside:
        return _run(here)
    _import_matplotlib()  # once, before the fork, for both
    with FigureWorker() as started:
        return started.run(here, beside)
