"""Running a sweep on Dask: an embedded ``LocalCluster`` or an existing cluster.

Each walk is one task (:func:`ezr.sweep.walk.run_walk`), keyed by the walk's id. The
client records every finished walk in the folder's journal as it arrives, so stopping a
sweep (Ctrl-C, a killed job) keeps what was done and a rerun starts where it stopped.
"""

from __future__ import annotations

import logging
import sys
import time
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ezr.errors import ConfigError, EzrError
from ezr.sweep.spec import Spec
from ezr.sweep.store import WalkStore, result_rows, write_tables
from ezr.sweep.walk import run_walk

__all__ = ["SweepOutcome", "run_sweep"]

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


@contextmanager
def _client(workers: int | None, scheduler: str | None) -> Iterator[Any]:
    """A Dask client on a new ``LocalCluster`` of ``workers`` processes, or ``scheduler``."""
    import dask
    from dask.distributed import Client, LocalCluster

    if scheduler is not None:
        try:
            client = Client(scheduler, timeout="10s")
        except (OSError, TimeoutError) as exc:
            raise EzrError(f"scheduler={scheduler!r} cannot be reached: {exc}") from None
        try:
            yield client
        finally:
            client.close()
        return
    environ = dict(dask.config.get("distributed.nanny.pre-spawn-environ"))
    environ["MALLOC_TRIM_THRESHOLD_"] = None  # None: not set
    settings = {**LOCAL_WORKER_CONFIG, "distributed.nanny.pre-spawn-environ": environ}
    with dask.config.set(settings):
        cluster = LocalCluster(
            n_workers=workers,
            threads_per_worker=1,  # MuJoCo and the compiled kernels are single-threaded
            processes=True,
            dashboard_address=":0",  # its HTTP server on a free port: sweeps side by side
            # CRITICAL, not ERROR: on a loaded machine a worker's last heartbeat can
            # reach the scheduler as it closes and log a traceback the user need not
            # see; a task's own error still reaches the client as an exception.
            silence_logs=logging.CRITICAL,
        )
    try:
        client = Client(cluster)
        try:
            yield client
        finally:
            client.close()
    finally:
        cluster.close()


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

    Args:
        spec: the sweep.
        out_dir: the sweep's folder (created; it may hold an earlier run's walks).
        workers: processes of the embedded ``LocalCluster`` (default: one per CPU).
        scheduler: address of a running Dask scheduler (``tcp://host:8786``) to use
            instead; its workers must have ezr installed.
        progress: show a progress bar on stderr (walks done, falls, errors, ETA).
        on_row: called with each walk's outcome as it arrives.

    Raises:
        ConfigError: ``workers`` is not a positive integer, or both ``workers`` and
            ``scheduler`` are given.
        EzrError: the scheduler cannot be reached.
    """
    from ezr.sweep.report import write_report

    if scheduler is not None and workers is not None:
        raise ConfigError("give workers or scheduler, not both")
    if workers is not None and (
        isinstance(workers, bool) or not isinstance(workers, int) or workers < 1
    ):
        raise ConfigError(f"workers={workers!r} must be an integer >= 1")
    start = time.perf_counter()
    walks = spec.walks()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    store = WalkStore(out)
    done_before = set(store.rows)
    todo = list({w.id: w for w in walks if w.id not in store}.values())
    n_workers = 0

    def tables() -> list[dict[str, Any]]:
        columns, rows = result_rows(spec, walks, store)
        write_tables(out, columns, rows)
        return rows

    try:
        if todo:
            n_workers = _run(todo, store, workers, scheduler, progress, on_row, tables)
    finally:
        rows = tables()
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
        with _client(workers, scheduler) as client:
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
                if time.perf_counter() - last_tables > TABLE_EVERY_S:
                    tables()
                    last_tables = time.perf_counter()
    finally:
        bar.close()
    return n_workers
