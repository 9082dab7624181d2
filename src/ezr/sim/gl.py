"""Whether this process has made an OpenGL context, for offscreen rendering.

Mesa's software rasterizer (llvmpipe) runs threads that belong to the context; in a process
forked after one was made, the first frame never returns. A forked worker is given
rendering only if it was forked before any context was made here
(:attr:`ezr.report.side_by_side.FigureWorker.renders`).
"""

from __future__ import annotations

__all__ = ["context_made", "note_context"]

_made = False


def note_context() -> None:
    """Record that this process has made an OpenGL context (a MuJoCo renderer)."""
    global _made
    _made = True


def context_made() -> bool:
    """Whether this process has made an OpenGL context."""
    return _made
