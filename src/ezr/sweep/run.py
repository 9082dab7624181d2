"""Running a sweep on Dask: an embedded ``LocalCluster`` or an existing cluster.

Each walk is one task (:func:`ezr.sweep.walk.run_walk`), keyed by the walk's id. The
client records every finished walk in the folder's journal as it arrives, so stopping a
sweep (Ctrl-C, a killed job) keeps what was done and a rerun starts where it stopped.
"""

from __future__ import annotations

import contextlib
import logging
import os
import re
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from types import FrameType
from typing import Any

from ezr.errors import ConfigError, EzrError
from ezr.io import check_out_dir
from ezr.sweep.spec import Spec
from ezr.sweep.store import JOURNAL, WalkStore, folder_lock, result_rows, write_tables
from ezr.sweep.walk import run_walk

__all__ = ["MAX_WORKERS_PER_CPU", "SweepOutcome", "check_scheduler", "max_workers", "run_sweep"]

#: Most worker processes of the embedded cluster per CPU (``--workers``).
MAX_WORKERS_PER_CPU = 4
#: The address forms of ``--scheduler``: ``[scheme://]host:port``.
SCHEDULER_SCHEMES = ("tcp", "tls", "ws", "wss", "ucx")
_HOST = re.compile(r"[A-Za-z0-9_]([A-Za-z0-9_.-]*[A-Za-z0-9_])?|\[[0-9A-Fa-f:.]+\]")

#: The tables are rewritten at least this often while a sweep runs [s].
TABLE_EVERY_S = 30.0
#: Dask settings of the embedded cluster's workers. Dask's nanny sets
#: ``MALLOC_TRIM_THRESHOLD_=65536`` in a worker's environment (memory back to the system
#: sooner), which slows a walk's many small numpy allocations by about 4 %; and its
#: event loop's watchdog and monitors wake every 20-500 ms and take the interpreter lock
#: from the walk. A walk holds no large data, so neither is of use here.
LOCAL_WORKER_CONFIG: dict[str, Any] = {
    "distributed.admin.tick.interval": "1s",
    "distributed.admin.system-monitor.interval": "5s",
    "distributed.worker.memory.monitor-interval": "1s",
}


@dataclass(frozen=True)
class SweepOutcome:
    """What a sweep did.

    Attributes:
        walks: walks in the spec (rows of its table).
        skipped: of them, already in the folder before this run.
        ran: walks run now (a walk that several rows share runs once).
        errors: walks of the spec (run now or before) that could not be planned or
            simulated.
        fell: walks of the spec that fell.
        wall_s: this run's wall time [s], cluster start included.
        workers: worker processes the run had (0 if it ran nothing).
        out_dir: the folder.
    """

    walks: int
    skipped: int
    ran: int
    errors: int
    fell: int
    wall_s: float
    workers: int
    out_dir: Path


def max_workers() -> int:
    """Most worker processes ``workers`` may ask for: :data:`MAX_WORKERS_PER_CPU` per CPU."""
    return MAX_WORKERS_PER_CPU * (os.cpu_count() or 1)


def check_scheduler(address: Any) -> str:
    """``address`` if it has the form of a Dask scheduler's address, else a ConfigError.

    Valid: ``tcp://host:port`` (also ``tls://``, ``ws://``, ``wss://``, ``ucx://``) or
    ``host:port`` (TCP), host a name, an IPv4 address or a bracketed IPv6 address, port
    1 to 65535. Whether a scheduler answers there is seen only on connecting.

    Raises:
        ConfigError: the address has none of those forms.
    """
    valid = (
        "valid is tcp://host:port, host:port or tls://, ws://, wss://, ucx:// host:port "
        "(port 1-65535)"
    )
    text = address if isinstance(address, str) else None
    if text is None or not text.isprintable() or len(text) > 1000:
        raise ConfigError(f"scheduler={address!r:.80} is not an address: {valid}")
    scheme, sep, rest = text.partition("://")
    if not sep:
        scheme, rest = "tcp", text
    host, colon, port = rest.rpartition(":")
    if (
        scheme not in SCHEDULER_SCHEMES
        or not colon
        or not _HOST.fullmatch(host)
        or not port.isdigit()
        or not 1 <= int(port) <= 65535
    ):
        raise ConfigError(f"scheduler={text!r:.80} is not an address: {valid}")
    return text


#: The loggers of the Dask machinery, silenced while a sweep's client and cluster close.
_LOGGERS = ("distributed", "tornado", "asyncio")
#: How long the embedded cluster's workers may take to start [s].
WORKER_START_S = 300.0


def _quiet_worker() -> None:
    """In a worker process: no closing logs, and Ctrl-C left to the client.

    Ctrl-C reaches every process of the terminal's process group; a worker that took
    it would print its traceback as it went down, and its closing logs after it (see
    also :func:`_block_sigint`, which covers a worker that is still starting).
    """
    logging.getLogger("distributed").setLevel(logging.CRITICAL)
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.SIG_IGN)


def dask_setup(worker: object) -> None:
    """Dask's preload hook (``distributed.worker.preload``): see :func:`_quiet_worker`."""
    _quiet_worker()


def _block_sigint(cluster: Any) -> None:
    """Block SIGINT in the thread of ``cluster``'s event loop, where workers are started.

    A thread's signal mask passes to the threads it starts and to their child
    processes, through ``exec``: the worker processes never receive Ctrl-C (the
    terminal sends it to the whole process group), not even while they import, and
    leave it to the client, which closes the cluster. Python runs signal handlers in
    the main thread only, so blocking SIGINT in another thread changes nothing else.
    """
    from multiprocessing import resource_tracker

    # Started first, here: starting it unblocks SIGINT in the thread that does.
    resource_tracker.ensure_running()
    done = threading.Event()

    def block() -> None:
        signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
        done.set()

    cluster.loop.add_callback(block)
    done.wait(10.0)


@contextmanager
def _quiet_close(*closing: Callable[[], object]) -> Iterator[None]:
    """At the block's end, silence Dask's loggers, then call each ``closing`` function.

    They are called in reverse order, each one's failure swallowed (a cluster
    interrupted as it started cannot always close cleanly, and there is nothing more to
    do about it); the loggers' levels are restored after.
    """
    levels = {name: logging.getLogger(name).level for name in _LOGGERS}
    try:
        yield
    finally:
        for name in _LOGGERS:
            logging.getLogger(name).setLevel(logging.CRITICAL + 1)
        try:
            for close in reversed(closing):
                with contextlib.suppress(Exception):
                    close()
        finally:
            for name, level in levels.items():
                logging.getLogger(name).setLevel(level)


@contextmanager
def _client(workers: int | None, scheduler: str | None) -> Iterator[Any]:
    """A Dask client on a new ``LocalCluster`` of ``workers`` processes, or ``scheduler``.

    Ctrl-C while the cluster and the client start is held back to the points where
    what has started can be closed (:func:`_sigint`): the cluster starts with no worker
    and then scales to ``workers``, waited for in short steps.
    """
    import dask
    from dask.distributed import Client, LocalCluster

    with contextlib.ExitStack() as stack:
        with _sigint(defer=True) as interrupted:
            if scheduler is not None:
                try:
                    client = Client(scheduler, timeout="10s")
                except (OSError, TimeoutError) as exc:
                    raise EzrError(f"scheduler={scheduler!r} cannot be reached: {exc}") from None
                stack.enter_context(_quiet_close(client.close))
            else:
                environ = dict(dask.config.get("distributed.nanny.pre-spawn-environ"))
                environ["MALLOC_TRIM_THRESHOLD_"] = None  # None: not set
                settings = {
                    **LOCAL_WORKER_CONFIG,
                    "distributed.nanny.pre-spawn-environ": environ,
                    # A worker (and one restarted later) ignores Ctrl-C: _quiet_worker.
                    "distributed.worker.preload": [__name__],
                }
                n_workers = workers if workers is not None else max(1, dask.system.CPU_COUNT)
                with dask.config.set(settings):
                    cluster = LocalCluster(
                        n_workers=0,
                        threads_per_worker=1,  # MuJoCo and the kernels are single-threaded
                        processes=True,
                        dashboard_address=":0",  # a free port: sweeps side by side
                        # CRITICAL, not ERROR: on a loaded machine a worker's last
                        # heartbeat can reach the scheduler as it closes and log a
                        # traceback the user need not see; a task's own error still
                        # reaches the client as an exception.
                        silence_logs=logging.CRITICAL,
                    )
                    stack.enter_context(_quiet_close(cluster.close))
                    _block_sigint(cluster)
                    cluster.scale(n_workers)
                client = Client(cluster)
                stack.enter_context(_quiet_close(client.close))
                _wait_for_workers(client, n_workers, interrupted)
        yield client


def _wait_for_workers(client: Any, n_workers: int, interrupted: threading.Event) -> None:
    """Wait for the cluster's workers, stopping at a Ctrl-C held back by :func:`_sigint`.

    Raises:
        EzrError: they did not start within :data:`WORKER_START_S`.
    """
    deadline = time.monotonic() + WORKER_START_S
    while True:
        if interrupted.is_set():
            raise KeyboardInterrupt
        try:
            client.wait_for_workers(n_workers, timeout=0.25)
            return
        except TimeoutError:
            if time.monotonic() > deadline:
                raise EzrError(
                    f"the embedded cluster's {n_workers} workers did not start within "
                    f"{WORKER_START_S:g} s"
                ) from None


def run_sweep(
    spec: Spec,
    out_dir: str | Path,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: bool = True,
    on_row: Callable[[Mapping[str, Any]], None] | None = None,
) -> SweepOutcome:
    """Run the spec's walks not yet in ``out_dir`` and write the results and figures.

    Writes ``out_dir/walks.jsonl`` (the journal), ``results.parquet``, ``results.csv``,
    ``summary.md`` and the figures (:mod:`ezr.sweep.report`).

    The tables and the report are written once the spec has a finished walk: a run that
    ends before its first walk (a scheduler that cannot be reached, Ctrl-C, SIGTERM)
    writes none, and removes the folder again if it made it. The folder is locked while
    the sweep runs (:func:`ezr.sweep.store.folder_lock`).

    Args:
        spec: the sweep.
        out_dir: the sweep's folder (created; it may hold an earlier run's walks).
        workers: processes of the embedded ``LocalCluster`` (default: one per CPU).
        scheduler: address of a running Dask scheduler (``tcp://host:8786``) to use
            instead; its workers must have ezr installed.
        progress: show a progress bar on stderr (walks done, falls, errors, ETA).
        on_row: called with each walk's outcome as it arrives.

    Raises:
        ConfigError: ``workers`` is not an integer from 1 to :func:`max_workers`, both
            ``workers`` and ``scheduler`` are given, or ``scheduler`` is not an address
            (:func:`check_scheduler`).
        EzrError: the scheduler cannot be reached, ``out_dir`` is a file, or another
            sweep holds ``out_dir``.
    """
    if scheduler is not None and workers is not None:
        raise ConfigError("give workers or scheduler, not both")
    if workers is not None and (
        isinstance(workers, bool)
        or not isinstance(workers, int)
        or not 1 <= workers <= max_workers()
    ):
        raise ConfigError(
            f"workers={workers!r} is not valid: give an integer from 1 to {max_workers()} "
            f"({MAX_WORKERS_PER_CPU} per CPU)"
        )
    if scheduler is not None:
        check_scheduler(scheduler)
    start = time.perf_counter()
    out = check_out_dir(out_dir)
    created = [p for p in (out, *out.parents) if not p.exists()]
    out.mkdir(parents=True, exist_ok=True)
    try:
        with folder_lock(out):
            return _sweep(spec, out, start, workers, scheduler, progress, on_row)
    finally:
        if not (out / JOURNAL).exists():  # no walk finished, ever: nothing to keep
            for folder in created:  # deepest first
                try:
                    folder.rmdir()
                except OSError:
                    break


def _sweep(
    spec: Spec,
    out: Path,
    start: float,
    workers: int | None,
    scheduler: str | None,
    progress: bool,
    on_row: Callable[[Mapping[str, Any]], None] | None,
) -> SweepOutcome:
    """:func:`run_sweep` on its locked folder.

    The folder is locked before the spec is expanded: a second sweep is refused at once.
    """
    from ezr.sweep.report import write_report

    walks = spec.walks()
    store = WalkStore(out)
    store.repair()
    done_before = set(store.rows)
    todo = list({w.id: w for w in walks if w.id not in store}.values())
    n_workers = 0
    rows: list[dict[str, Any]] = []

    def tables() -> list[dict[str, Any]]:
        columns, rows = result_rows(spec, walks, store)
        if rows:  # a table with no row is no result: write none
            write_tables(out, columns, rows)
        return rows

    try:
        if todo:
            n_workers = _run(todo, store, workers, scheduler, progress, on_row, tables)
    finally:
        rows = tables()
    if rows:
        write_report(spec, rows, out)
    return SweepOutcome(
        walks=len(walks),
        skipped=sum(1 for w in walks if w.id in done_before),
        ran=len(todo),
        errors=sum(1 for r in rows if r["error"]),
        fell=sum(1 for r in rows if r["fell"]),
        wall_s=time.perf_counter() - start,
        workers=n_workers,
        out_dir=out,
    )


@contextmanager
def _sigint(defer: bool = False) -> Iterator[threading.Event]:
    """Ctrl-C in this block sets the event yielded; it also raises KeyboardInterrupt.

    At once, or with ``defer`` at the block's end (the code in it checks the event
    where it can stop). The event matters even without ``defer``: Python loses an
    exception raised while a weak reference's callback or a destructor runs (it prints
    "Exception ignored" and goes on), and Dask's client runs many, so the loop over the
    walks checks it too. Outside the main thread nothing changes.
    """
    event = threading.Event()
    if threading.current_thread() is not threading.main_thread():
        yield event
        return

    def handler(signum: int, frame: FrameType | None) -> None:
        event.set()
        if not defer:
            raise KeyboardInterrupt

    previous = signal.signal(signal.SIGINT, handler)
    try:
        yield event
    finally:
        signal.signal(signal.SIGINT, signal.SIG_DFL if previous is None else previous)
    if event.is_set():
        raise KeyboardInterrupt


def _run(
    todo: list[Any],
    store: WalkStore,
    workers: int | None,
    scheduler: str | None,
    progress: bool,
    on_row: Callable[[Mapping[str, Any]], None] | None,
    tables: Callable[[], object],
) -> int:
    """Submit the walks, journal each as it finishes; the number of workers used."""
    from dask.distributed import as_completed
    from tqdm import tqdm

    by_key = {f"ezr-walk-{w.id}": w for w in todo}
    bar = tqdm(total=len(todo), desc="ezr sweep", unit="walk", file=sys.stderr,
               disable=not progress, dynamic_ncols=True)  # fmt: skip
    errors = fell = 0
    last_tables = time.perf_counter()
    try:
        with _client(workers, scheduler) as client, _sigint() as interrupted:
            n_workers = len(client.scheduler_info(n_workers=-1)["workers"])
            futures = client.map(run_walk, [w.payload() for w in todo], key=list(by_key))
            for future in as_completed(futures):
                walk = by_key[future.key]
                try:
                    row = future.result()
                except Exception as exc:  # the worker died or the task could not run
                    row = {"id": walk.id, "error": type(exc).__name__,
                           "message": f"the task failed: {exc}"}  # fmt: skip
                store.add(row)
                errors += bool(row.get("error"))
                fell += bool(row.get("fell"))
                bar.set_postfix_str(f"fell {fell}, errors {errors}", refresh=False)
                bar.update()
                if on_row is not None:
                    on_row(row)
                if interrupted.is_set():  # a Ctrl-C whose exception was lost
                    raise KeyboardInterrupt
                if time.perf_counter() - last_tables > TABLE_EVERY_S:
                    tables()
                    last_tables = time.perf_counter()
    finally:
        bar.close()
    return n_workers
