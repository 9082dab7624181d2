"""Running a sweep on Dask: an embedded ``LocalCluster`` or an existing cluster.

Each walk is one task (:func:`ezr.sweep.walk.run_walk`), keyed by the walk's id. The
client records every finished walk in the folder's journal as it arrives, so stopping a
sweep (Ctrl-C, a killed job) keeps what was done and a rerun starts where it stopped.
The cluster itself, its start, its workers and its quiet close, is
:mod:`ezr.sweep.cluster`'s.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ezr.errors import ConfigError
from ezr.io import check_out_dir
from ezr.sweep.cluster import MAX_WORKERS_PER_CPU, _client, _sigint, check_scheduler, max_workers
from ezr.sweep.spec import Spec
from ezr.sweep.store import JOURNAL, REPLAYS, WalkStore, folder_lock, result_rows, write_tables
from ezr.sweep.walk import run_walk

__all__ = ["MAX_WORKERS_PER_CPU", "SweepOutcome", "check_scheduler", "max_workers", "run_sweep"]

#: The tables are rewritten at least this often while a sweep runs [s].
TABLE_EVERY_S = 30.0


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
        report: the report files written (``summary.md`` and the studies' figures).
    """

    walks: int
    skipped: int
    ran: int
    errors: int
    fell: int
    wall_s: float
    workers: int
    out_dir: Path
    report: tuple[Path, ...] = ()


def run_sweep(
    spec: Spec,
    out_dir: str | Path,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: bool = True,
    on_row: Callable[[Mapping[str, Any]], None] | None = None,
    replays: bool = False,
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
        replays: each walk also writes its browser replay, ``out_dir/replays/<id>.html``
            (:mod:`ezr.report.replay`; a finished walk without one runs again), and
            ``summary.md`` links them. With ``scheduler``, the workers must see
            ``out_dir`` (a shared file system).

    Raises:
        ConfigError: ``workers`` is not an integer from 1 to
            :func:`~ezr.sweep.cluster.max_workers`, both ``workers`` and ``scheduler`` are
            given, or ``scheduler`` is not an address
            (:func:`~ezr.sweep.cluster.check_scheduler`).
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
            replay_dir = out / REPLAYS if replays else None
            return _sweep(spec, out, start, workers, scheduler, progress, on_row, replay_dir)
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
    replay_dir: Path | None,
) -> SweepOutcome:
    """:func:`run_sweep` on its locked folder.

    The folder is locked before the spec is expanded: a second sweep is refused at once.
    """
    from ezr.sweep.report import write_report

    walks = spec.walks()
    store = WalkStore(out)
    store.repair()
    done_before = set(store.rows)

    def wanted(w: Any) -> bool:
        if w.id not in store:
            return True
        return (replay_dir is not None and not store.rows[w.id].get("error")
                and not (replay_dir / f"{w.id}.html").is_file())  # fmt: skip

    todo = list({w.id: w for w in walks if wanted(w)}.values())
    payloads = [w.payload() for w in todo]
    if replay_dir is not None:
        replay_dir.mkdir(exist_ok=True)
        for p in payloads:
            p["replay"] = str((replay_dir / f"{p['id']}.html").resolve())
    n_workers = 0
    rows: list[dict[str, Any]] = []

    def tables() -> list[dict[str, Any]]:
        columns, rows = result_rows(spec, walks, store)
        if rows:  # a table with no row is no result: write none
            write_tables(out, columns, rows)
        return rows

    try:
        if todo:
            n_workers = _run(todo, payloads, store, workers, scheduler, progress, on_row, tables)
    finally:
        rows = tables()
    report = write_report(spec, rows, out) if rows else []
    rerun = {w.id for w in todo}
    return SweepOutcome(
        walks=len(walks),
        skipped=sum(1 for w in walks if w.id in done_before and w.id not in rerun),
        ran=len(todo),
        errors=sum(1 for r in rows if r["error"]),
        fell=sum(1 for r in rows if r["fell"]),
        wall_s=time.perf_counter() - start,
        workers=n_workers,
        out_dir=out,
        report=tuple(report),
    )


def _run(
    todo: list[Any],
    payloads: list[dict[str, Any]],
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
            futures = client.map(run_walk, payloads, key=list(by_key))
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
