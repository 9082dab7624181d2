"""A sweep folder's results: the journal of every walk run, and the tables of a spec.

``DIR/walks.jsonl`` is the journal: one JSON line per finished walk (its id and
outcome), appended and flushed as each walk ends, so an interrupted sweep loses no
finished walk and a rerun skips every id in it. ``DIR/results.parquet`` and
``DIR/results.csv`` are the current spec's table: one row per walk of the spec with its
labels (study, robot, mode, stabilizer, profile, every varied parameter and the
perturbation) and its outcome; they are rewritten whole (to a temporary name, then
renamed) as the sweep goes and at its end.
"""

from __future__ import annotations

import errno
import fcntl
import json
import os
from collections.abc import Iterable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from ezr.errors import EzrError
from ezr.io import write_atomic
from ezr.sim.perturb import Perturbation
from ezr.sim.verdict import not_clean
from ezr.sweep.spec import Spec, Walk
from ezr.sweep.walk import OUTCOME_KEYS

__all__ = ["JOURNAL", "LOCK", "REPLAYS", "TABLES", "WalkStore", "folder_lock", "result_rows",
           "write_tables"]  # fmt: skip

JOURNAL = "walks.jsonl"
#: The folder of a sweep's replays (``--replays``), one ``<walk id>.html`` per walk.
REPLAYS = "replays"
#: The lock file a running sweep holds in its folder (removed when it ends).
LOCK = ".ezr-sweep.lock"
#: The spec's tables, rewritten whole.
TABLES = ("results.parquet", "results.csv")
#: The label columns every row starts with.
LABEL_KEYS: tuple[str, ...] = ("id", "study", "robot", "mode", "stabilizer", "profile")


@contextmanager
def folder_lock(folder: Path) -> Iterator[None]:
    """Hold the sweep folder ``folder`` for this process (an ``flock`` on its lock file).

    A second sweep on the same folder, in this process or another, is refused while
    the first runs; the lock goes with the process, so a killed sweep leaves none. The
    lock file is removed at the end.

    Raises:
        EzrError: another sweep holds the folder.
    """
    path = folder / LOCK
    while True:
        fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o666)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as exc:
            os.close(fd)
            if exc.errno not in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
                raise EzrError(f"--out {str(folder)!r} cannot be locked: {exc}") from None
            raise EzrError(
                f"--out {str(folder)!r} is in use by another sweep (it holds {LOCK}): wait "
                "for it to end or sweep into another folder"
            ) from None
        try:  # the file may have been removed by the sweep that held it: lock the new one
            if os.stat(path).st_ino == os.fstat(fd).st_ino:
                break
        except FileNotFoundError:
            pass
        os.close(fd)
    try:
        yield
    finally:
        try:
            os.unlink(path)  # while still held: a waiting sweep sees another file
        finally:
            os.close(fd)


def _row(line: bytes) -> dict[str, Any] | None:
    """A journal line's row, or None for a line that is not one (cut short, garbled)."""
    try:
        row = json.loads(line.decode("utf-8"))
    except ValueError:  # UnicodeDecodeError is one
        return None
    return row if isinstance(row, dict) and isinstance(row.get("id"), str) else None


class WalkStore:
    """The journal of a sweep folder: finished walks by id.

    Lines that are not rows (not UTF-8, not JSON, cut short by a crash) are skipped:
    their walks run again. Hold :func:`folder_lock` and call :meth:`repair` before
    :meth:`add`, so that a cut-short last line does not swallow the next row.
    """

    def __init__(self, folder: Path) -> None:
        self.path = folder / JOURNAL
        self.rows: dict[str, dict[str, Any]] = {}
        self._tail = b""
        if self.path.is_file():
            data = self.path.read_bytes()
            lines = data.split(b"\n")
            self._tail = lines.pop()  # after the last newline: b"" unless cut short
            for line in lines:
                row = _row(line)
                if row is not None:
                    self.rows[row["id"]] = row
            tail = _row(self._tail) if self._tail.strip() else None
            if tail is not None:  # a whole row that only lacks its newline
                self.rows[tail["id"]] = tail

    def __contains__(self, walk_id: object) -> bool:
        return walk_id in self.rows

    def repair(self) -> None:
        """End the journal on a newline: a cut-short last line is cut off, a row kept."""
        if not self._tail:
            return
        if _row(self._tail) is not None or not self._tail.strip():
            with self.path.open("ab") as f:
                f.write(b"\n")
                os.fsync(f.fileno())
        else:
            with self.path.open("r+b") as f:
                f.truncate(self.path.stat().st_size - len(self._tail))
                os.fsync(f.fileno())
        self._tail = b""

    def add(self, row: Mapping[str, Any]) -> None:
        """Record a finished walk (appended to the journal at once, on a line of its own)."""
        self.repair()
        self.rows[str(row["id"])] = dict(row)
        with self.path.open("a", encoding="utf-8") as f:
            f.write(json.dumps(row, sort_keys=True) + "\n")
            f.flush()
            os.fsync(f.fileno())


def _columns(spec: Spec) -> list[str]:
    varied = [k for s in spec.studies for a in s.axes for k in a.keys]
    perturb = [f"perturb.{k}" for k in Perturbation().to_dict()]
    labels = list(dict.fromkeys([*LABEL_KEYS, *varied, *perturb]))
    return [*labels, "clean", "not_clean", *OUTCOME_KEYS]


def result_rows(
    spec: Spec, walks: Sequence[Walk], store: WalkStore
) -> tuple[list[str], list[dict[str, Any]]]:
    """The spec's table: columns and one row per finished walk, in the spec's order.

    A row has the walk's labels (a parameter a study does not vary is None there; every
    ``perturb.*`` column holds the walk's value, defaults included), ``clean`` and
    ``not_clean``, why not (:func:`ezr.sim.verdict.not_clean`, with the spec's
    ``clean_tilt_deg``; None for an error row) and the outcome
    (:data:`ezr.sweep.walk.OUTCOME_KEYS`).
    """
    columns = _columns(spec)
    nominal = Perturbation().to_dict()
    rows = []
    for walk in walks:
        outcome = store.rows.get(walk.id)
        if outcome is None:
            continue
        row: dict[str, Any] = dict.fromkeys(columns)
        row.update(id=walk.id, study=walk.study, robot=walk.robot, mode=walk.mode,
                   stabilizer=walk.stabilizer, profile=walk.profile)  # fmt: skip
        for key, default in nominal.items():
            row[f"perturb.{key}"] = walk.perturb.get(key, default)
        row.update(walk.labels)  # a push's direction shows even when it has no force
        for key in OUTCOME_KEYS:
            row[key] = outcome.get(key)
        if not row["error"]:
            row["not_clean"] = not_clean(row, spec.clean_tilt_deg)
            row["clean"] = row["not_clean"] is None
        rows.append(row)
    return columns, rows


def write_tables(folder: Path, columns: Sequence[str], rows: Iterable[Mapping[str, Any]]) -> None:
    """``results.parquet`` and ``results.csv``, each replaced whole.

    Raises:
        EzrError: a column mixes types that Arrow cannot hold in one column.
    """
    import pyarrow as pa
    import pyarrow.csv as pcsv
    import pyarrow.parquet as pq

    data = {c: [r.get(c) for r in rows] for c in columns}
    try:
        table = pa.table({c: pa.array(v) for c, v in data.items()})
    except (pa.ArrowInvalid, pa.ArrowTypeError) as exc:
        raise EzrError(f"the sweep's results cannot be tabled: {exc}") from None
    write_atomic(folder / "results.parquet", lambda p: pq.write_table(table, p))
    write_atomic(folder / "results.csv", lambda p: pcsv.write_csv(table, p))
