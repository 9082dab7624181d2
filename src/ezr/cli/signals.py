"""SIGTERM as an exception raised where the process is, so that every cleanup runs."""

from __future__ import annotations

import os
import signal
import threading
from types import FrameType

from ezr.io import request_abort

__all__ = ["Terminated", "on_sigterm"]


class Terminated(BaseException):
    """SIGTERM, raised where the process is so that every cleanup runs.

    A ``BaseException``, like ``KeyboardInterrupt``, so that no ``except Exception`` on
    the way (a video writer's, a solver's fallback) turns it into another error.
    """


def _in_compiler(frame: FrameType | None) -> bool:
    """Whether the interrupted code is numba's compiler or llvmlite (its ctypes callbacks)."""
    while frame is not None:
        name = frame.f_code.co_filename
        if (
            "llvmlite" in name
            or f"{os.sep}numba{os.sep}" in name
            or f"{os.sep}ctypes{os.sep}" in name
        ):
            return True
        frame = frame.f_back
    return False


def on_sigterm(signum: int, frame: FrameType | None) -> None:
    """SIGTERM: ask every job to stop, and raise :class:`Terminated` where it is."""
    request_abort()  # holds even if the exception below is swallowed somewhere
    if _in_compiler(frame):
        # An exception raised inside an llvmlite callback is lost and leaves the compiler
        # broken (a crash, not a clean exit): ask again once it is out of there.
        threading.Timer(0.05, os.kill, (os.getpid(), signal.SIGTERM)).start()
        return
    raise Terminated
