"""Command-line interface: ``ezr plan``, ``simulate``, ``compare``, ``demo``, ``sweep``, ``robots``.

A thin layer: it parses arguments (:mod:`ezr.cli.parser`), calls the library
(:mod:`ezr.cli.commands`) and prints. Any :class:`~ezr.errors.EzrError` becomes one line
on stderr and exit status 2; Ctrl-C exits 130 and SIGTERM 143, leaving nothing behind.
"""

from __future__ import annotations

import gc
import os
import signal
import sys
import threading
from collections.abc import Sequence
from typing import NoReturn

from ezr.cli.parser import EXIT_ERROR, build_parser
from ezr.cli.signals import Terminated, on_sigterm
from ezr.errors import EzrError
from ezr.io import Aborted, abort_requested, check_out_dir, clear_abort

__all__ = ["build_parser", "main", "run"]


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``ezr`` command line; return the exit status."""
    # Offscreen rendering needs an OpenGL platform chosen before MuJoCo is imported;
    # EGL renders on the CPU without a display.
    os.environ.setdefault("MUJOCO_GL", "egl")
    parser = build_parser()
    args = parser.parse_args(argv)
    previous = signal.getsignal(signal.SIGTERM)
    in_main_thread = threading.current_thread() is threading.main_thread()
    if in_main_thread:
        signal.signal(signal.SIGTERM, on_sigterm)
    clear_abort()
    try:
        if getattr(args, "out", None) is not None:
            check_out_dir(args.out)  # before any work
        args.func(args)
        if abort_requested():
            raise Terminated
    except Aborted:
        print(f"ezr {args.command}: terminated", file=sys.stderr)
        return 143
    except EzrError as exc:
        print(f"ezr {args.command}: error: {exc}", file=sys.stderr)
        return EXIT_ERROR
    except BrokenPipeError:  # `ezr robots | head`: the reader has what it wanted
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())  # no second error flushing stdout at exit
        return 128 + signal.SIGPIPE
    except OSError as exc:
        print(f"ezr {args.command}: error: {exc}", file=sys.stderr)
        return EXIT_ERROR
    except KeyboardInterrupt:
        print(f"ezr {args.command}: interrupted", file=sys.stderr)
        return 130
    except Terminated:
        print(f"ezr {args.command}: terminated", file=sys.stderr)
        return 143
    except SystemError as exc:
        # A signal that arrives inside compiled (numba) code surfaces as a SystemError
        # whose context is the handler's exception.
        cause = exc.__cause__ or exc.__context__
        if isinstance(cause, Terminated | Aborted):
            print(f"ezr {args.command}: terminated", file=sys.stderr)
            return 143
        if isinstance(cause, KeyboardInterrupt):
            print(f"ezr {args.command}: interrupted", file=sys.stderr)
            return 130
        return _internal_error(args.command, exc)
    except Exception as exc:  # a bug, not bad input: still one line, the traceback on demand
        return _internal_error(args.command, exc)
    finally:
        if in_main_thread:
            signal.signal(signal.SIGTERM, previous)
    return 0


def run() -> NoReturn:
    """The ``ezr`` console script: :func:`main`, then exit with its status.

    What is still alive is frozen out of the garbage collector first: the interpreter's
    teardown would otherwise search every object numba, MuJoCo and matplotlib made for
    reference cycles, only to free memory the exit frees anyway (0.13 s of
    ``ezr plan``'s 2.1 s). Every file is written and closed by then.
    """
    status = main()
    gc.freeze()
    sys.exit(status)


#: Set to show the traceback of an internal error instead of its one line.
DEBUG_ENV = "EZR_DEBUG"


def _internal_error(command: str, exc: Exception) -> int:
    """One line for an error that is ezr's, not the input's (exit status 1)."""
    if os.environ.get(DEBUG_ENV):
        raise exc
    print(
        f"ezr {command}: internal error: {type(exc).__name__}: {exc} (a bug in ezr: "
        f"{DEBUG_ENV}=1 shows the traceback; please report it with the command)",
        file=sys.stderr,
    )
    return 1
