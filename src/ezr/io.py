"""File writing and reading: outputs appear whole or not at all; ``.npz`` with JSON meta."""

from __future__ import annotations

import json
import math
import os
import tempfile
import threading
from collections.abc import Callable, Iterable, Iterator, Mapping
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "Aborted",
    "abort_requested",
    "atomic_path",
    "check_out_dir",
    "clear_abort",
    "load_npz",
    "request_abort",
    "save_npz",
    "staged_directory",
    "write_atomic",
    "write_json",
]


class Aborted(Exception):
    """A termination was requested (:func:`request_abort`): nothing is committed."""


_abort = threading.Event()


def read_regular(path: str | Path, name: str, max_bytes: int, expected: str) -> bytes:
    """The bytes of a regular file of at most ``max_bytes``; ``name`` names it in errors.

    Only a regular file is opened (not a device such as ``/dev/zero``, a pipe or a
    folder), and never more than ``max_bytes`` + 1 bytes of it are read.

    Args:
        path: the file.
        name: how errors name it (``"config file 'a.toml'"``).
        max_bytes: the largest size accepted [bytes].
        expected: what a regular file should be, for the error (``"a TOML file"``).

    Raises:
        ConfigError: missing, not a regular file, unreadable or larger than ``max_bytes``.
    """
    import stat

    from ezr.errors import ConfigError

    path = Path(path)
    try:
        regular = stat.S_ISREG(path.stat().st_mode)
        if regular:  # never opened otherwise: a pipe would block, a device never end
            with path.open("rb") as f:
                raw = f.read(max_bytes + 1)
    except FileNotFoundError:
        raise ConfigError(f"{name} does not exist") from None
    except (OSError, ValueError) as exc:  # ValueError: a NUL byte in the path
        raise ConfigError(f"{name} cannot be read: {exc}") from None
    if not regular:
        raise ConfigError(f"{name} is not a regular file: give {expected}")
    if len(raw) > max_bytes:
        raise ConfigError(f"{name} is larger than {max_bytes} bytes ({max_bytes / 2**20:g} "
                          f"MiB): {expected} is at most that")  # fmt: skip
    return raw


def request_abort() -> None:
    """Ask every later :func:`staged_directory` commit to fail (a signal handler's job).

    A signal handler's exception can be lost (raised inside a destructor it is only
    printed); this flag makes sure the outputs of an interrupted run never appear.
    """
    _abort.set()


def clear_abort() -> None:
    """Forget an earlier :func:`request_abort` (at the start of a new job)."""
    _abort.clear()


def abort_requested() -> bool:
    """Whether :func:`request_abort` was called in this process."""
    return _abort.is_set()


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


@contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; rename it to ``path`` if the block succeeds."""
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.stem}-", suffix=target.suffix, dir=target.parent)
    os.close(fd)
    tmp_path = Path(tmp)
    os.chmod(tmp_path, 0o666 & ~_umask())
    try:
        yield tmp_path
        os.replace(tmp_path, target)
    finally:
        if tmp_path.exists():
            tmp_path.unlink()


def write_atomic(path: str | Path, write: Callable[[Path], object]) -> Path:
    """Call ``write(tmp)`` and move the result to ``path``; return ``path``."""
    with atomic_path(path) as tmp:
        write(tmp)
    return Path(path)


@contextmanager
def staged_directory(out_dir: str | Path) -> Iterator[Path]:
    """Yield a staging folder whose files move into ``out_dir`` only if the block succeeds.

    A failure part-way (an exception, Ctrl-C, or SIGTERM once the CLI has turned it into
    an exception) leaves ``out_dir`` as it was: nothing half-written appears there, and an
    ``out_dir`` this call created is removed again.

    Raises:
        EzrError: ``out_dir`` is empty or names an existing file.
    """
    target = check_out_dir(out_dir)
    created = [p for p in (target, *target.parents) if not p.exists()]
    target.mkdir(parents=True, exist_ok=True)
    stage = Path(tempfile.mkdtemp(prefix=".staging-", dir=target))
    ok = False
    try:
        yield stage
        if _abort.is_set():
            raise Aborted("terminated: the outputs are not committed")
        for item in sorted(stage.rglob("*")):
            if item.is_file():
                dest = target / item.relative_to(stage)
                dest.parent.mkdir(parents=True, exist_ok=True)
                os.replace(item, dest)
        ok = True
    finally:
        for item in sorted(stage.rglob("*"), reverse=True):
            item.rmdir() if item.is_dir() else item.unlink()
        stage.rmdir()
        if not ok:
            for folder in created:  # deepest first
                try:
                    folder.rmdir()
                except OSError:
                    break


def check_out_dir(out_dir: str | Path) -> Path:
    """An output folder path that can be used: not empty, not an existing file.

    Raises:
        EzrError: the path is empty or names an existing file (or a file is where one of
            its parent folders would be).
    """
    from ezr.errors import EzrError

    if str(out_dir).strip() == "":
        raise EzrError("--out '' is empty: give the output folder")
    target = Path(out_dir)
    for p in (target, *target.parents):
        if p.exists() and not p.is_dir():
            raise EzrError(f"--out {str(target)!r}: {str(p)!r} is a file, not a folder")
    return target


#: zlib level of the ``.npz`` files written: 1 writes a walk's simulation in 60 % of
#: numpy's level 6's time (113 against 185 ms for the demo's ``sim.npz``), 1 % larger.
NPZ_COMPRESS_LEVEL = 1
#: The time stamp of every ``.npz`` member: the same inputs write the same bytes.
_NPZ_TIME = (1980, 1, 1, 0, 0, 0)


def save_npz(path: str | Path, arrays: Mapping[str, Any], meta: str) -> Path:
    """Write ``arrays`` and a JSON ``meta`` string to a compressed ``.npz`` (atomically).

    The layout of ``numpy.savez_compressed`` (one ``.npy`` member per array, read by
    ``numpy.load``) at zlib level :data:`NPZ_COMPRESS_LEVEL`, with fixed time stamps.
    """
    import io
    import zipfile

    payload: dict[str, Any] = {"meta": np.array(meta), **arrays}

    def write(tmp: Path) -> None:
        with zipfile.ZipFile(tmp, "w") as archive:
            for name, value in payload.items():
                member = io.BytesIO()
                np.lib.format.write_array(member, np.asanyarray(value), allow_pickle=False)
                archive.writestr(zipfile.ZipInfo(f"{name}.npy", _NPZ_TIME), member.getbuffer(),
                                 zipfile.ZIP_DEFLATED, NPZ_COMPRESS_LEVEL)  # fmt: skip

    return write_atomic(path, write)


def load_npz(
    path: str | Path, what: str, required: Iterable[str]
) -> tuple[dict[str, NDArray[Any]], dict[str, Any]]:
    """Read an ``.npz`` written by :func:`save_npz`: its arrays and its decoded ``meta``.

    Args:
        path: the file.
        what: what the file is, for messages (``"pattern"``, ``"simulation"``).
        required: array names that must be present.

    Raises:
        PatternError: the file is missing, unreadable, lacks a required array, or its
            ``meta`` is not a JSON object.
    """
    import zipfile

    from ezr.errors import PatternError

    path = Path(path)
    if path.is_dir():
        raise PatternError(f"{what} file {str(path)!r} is a directory, not an .npz file")
    try:
        data = np.load(path, allow_pickle=False)
        if not isinstance(data, np.lib.npyio.NpzFile):
            raise ValueError("it holds a single array (.npy), not an .npz archive")
        with data:
            arrays = {k: data[k] for k in data.files}
    except FileNotFoundError:
        raise PatternError(f"{what} file {str(path)!r} does not exist") from None
    except (OSError, ValueError, EOFError, KeyError, zipfile.BadZipFile) as exc:
        reason = str(exc) or type(exc).__name__
        raise PatternError(f"{what} file {str(path)!r} cannot be read: {reason}") from None
    missing = [k for k in (*required, "meta") if k not in arrays]
    if missing:
        raise PatternError(f"{what} file {str(path)!r} lacks {', '.join(missing)}")
    raw = arrays.pop("meta")
    if raw.dtype.kind not in "US" or raw.shape != ():
        raise PatternError(f"{what} file {str(path)!r}: meta must be one JSON string")
    try:
        meta = json.loads(str(raw))
    except ValueError as exc:
        raise PatternError(f"{what} file {str(path)!r}: meta is not JSON ({exc})") from None
    if not isinstance(meta, dict):
        raise PatternError(
            f"{what} file {str(path)!r}: meta must be a JSON object, got {type(meta).__name__}"
        )
    return arrays, meta


def _json_safe(value: Any) -> Any:
    """JSON-safe copy: NaN and infinities become None."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, Mapping):
        return {str(k): _json_safe(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_json_safe(v) for v in value]
    return value


def write_json(path: str | Path, data: Mapping[str, Any]) -> Path:
    """Write ``data`` as indented JSON (atomically); NaN and infinities become null."""
    text = json.dumps(_json_safe(data), indent=2, allow_nan=False) + "\n"
    return write_atomic(path, lambda tmp: tmp.write_text(text, encoding="utf-8"))
