"""The Dask cluster of a sweep: an embedded ``LocalCluster`` or an existing scheduler.

:func:`_client` starts one (or connects to one) and closes it quietly; Ctrl-C while it
starts is held back (:func:`_sigint`) to where what has started can be closed, and the
embedded cluster's workers leave Ctrl-C to the client (:func:`dask_setup`, the workers'
preload, and :func:`_block_sigint`).
"""

from __future__ import annotations

import contextlib
import logging
import os
import re
import signal
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from types import FrameType
from typing import Any

from ezr.errors import ConfigError, EzrError

__all__ = ["MAX_WORKERS_PER_CPU", "check_scheduler", "max_workers"]

#: Most worker processes of the embedded cluster per CPU (``--workers``).
MAX_WORKERS_PER_CPU = 4
#: The address forms of ``--scheduler``: ``[scheme://]host:port``.
SCHEDULER_SCHEMES = ("tcp", "tls", "ws", "wss", "ucx")
_HOST = re.compile(r"[A-Za-z0-9_]([A-Za-z0-9_.-]*[A-Za-z0-9_])?|\[[0-9A-Fa-f:.]+\]")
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
                    # The workers start on the cluster's event loop, later: the settings
                    # (preload, environment) must hold until they are up.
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
