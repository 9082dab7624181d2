"""A running simulation in a browser, served on one port (``ezr simulate --viewer web``).

:class:`LiveView` serves the replay page (:mod:`ezr.report.replay`) in its live form: the
robot's shapes and its plan at once, then the frames as the simulation makes them (the
page polls ``frames?from=K``), paced to real time; when the walk ends, the whole replay
with its plots at ``replay``. For a remote machine, forward the port
(``ssh -L 8765:localhost:8765 host``) or serve on every interface (``host="0.0.0.0"``).
"""

from __future__ import annotations

import json
import threading
import time
import urllib.parse
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from typing import TYPE_CHECKING, Any

import numpy as np

from ezr.errors import EzrError
from ezr.report.replay import page
from ezr.report.replay_scene import (
    b64,
    live_scene,
    planned_qpos,
    poses,
    scene,
    shape_bodies,
)
from ezr.sim.video import FrameClock

if TYPE_CHECKING:
    import mujoco

    from ezr.pattern import Pattern
    from ezr.sim.result import SimulationResult

__all__ = ["DEFAULT_PORT", "LiveView"]

#: The port ``ezr simulate --viewer web`` serves on unless told otherwise.
DEFAULT_PORT = 8765

_WAITING = (
    b"<!doctype html><meta charset='utf-8'><meta http-equiv='refresh' content='1'>"
    b"<title>ezr</title><p>ezr: waiting for the walk to start</p>"
)


class LiveView:
    """Serves a simulation to a browser while it runs; a frame sink for the closed loop.

    Call :meth:`begin` with the walk's plan, pass the view as the simulation's ``watch``
    (it is called with MuJoCo's data before every control step), then :meth:`end` with
    the result; :meth:`close` stops the server.

    Args:
        host: the interface to serve on.
        port: the port (0: any free one; :attr:`url` says which).
        fps: frames per second of walk sent to the browser.
        realtime: hold the simulation back to real time (what a watcher expects).

    Raises:
        EzrError: the port cannot be served on (in use, or not allowed).
    """

    def __init__(
        self,
        host: str = "127.0.0.1",
        port: int = DEFAULT_PORT,
        fps: float = 25.0,
        realtime: bool = True,
    ) -> None:
        self.fps = float(fps)
        self.realtime = realtime
        self._lock = threading.Lock()
        self._page = _WAITING
        self._replay: bytes | None = None
        self._blocks: list[dict[str, Any]] = []
        self._frame_clock = FrameClock(self.fps)
        self._clock: tuple[float, float] | None = None
        self._model: mujoco.MjModel | None = None
        self._pattern: Pattern | None = None
        view = self

        class Handler(BaseHTTPRequestHandler):
            def do_GET(self) -> None:
                """Answer a GET (the page, its frames, the replay)."""
                view._answer(self)

            def log_message(self, format: str, *args: Any) -> None:
                """Keep the terminal for the walk's own lines."""

        try:
            self._server = ThreadingHTTPServer((host, port), Handler)
        except OSError as exc:
            raise EzrError(
                f"--port {port}: cannot serve on {host}:{port} ({exc.strerror or exc}); "
                "give another port"
            ) from exc
        self._server.daemon_threads = True
        self._thread = threading.Thread(target=self._server.serve_forever, daemon=True)
        self._thread.start()

    @property
    def url(self) -> str:
        """The page's address."""
        host, port = self._server.server_address[:2]
        return f"http://{host!s}:{port}/"

    def begin(self, pattern: Pattern, model: mujoco.MjModel | None = None) -> None:
        """Show the walk's robot and plan; frames follow from the simulation."""
        import mujoco

        from ezr.robots.model import load_model

        self._model = load_model(robot=pattern.robot) if model is None else model
        self._pattern = pattern
        self._bodies = shape_bodies(self._model)
        self._data = mujoco.MjData(self._model)
        self._pelvis = self._model.body("pelvis").id
        text = page(live_scene(self._model, pattern)).encode("utf-8")
        with self._lock:
            self._page = text

    def __call__(self, data: mujoco.MjData, t: float) -> None:
        """Record a frame of the running simulation if one is due at time ``t`` [s]."""
        if self._model is None or self._pattern is None or not self._frame_clock.due(t):
            return
        qpos = data.qpos.copy()[None, :]
        ghost = planned_qpos(self._pattern, np.array([t]))
        block = {
            "t": b64(np.array([t])),
            "body": poses(self._model, qpos, self._bodies),
            "ghost": None if ghost is None else poses(self._model, ghost, self._bodies),
            "com": b64(data.subtree_com[self._pelvis][None, :]),
        }
        with self._lock:
            self._blocks.append(block)
        if self.realtime:
            wall = time.perf_counter()
            if self._clock is None:
                self._clock = (wall, t)
            ahead = (t - self._clock[1]) - (wall - self._clock[0])
            if ahead > 0:
                time.sleep(ahead)

    def end(self, result: SimulationResult) -> None:
        """The walk is done: serve its whole replay at ``replay``."""
        assert self._model is not None
        text = page(scene(result, self._model, self._pattern)).encode("utf-8")
        with self._lock:
            self._replay = text

    def close(self) -> None:
        """Stop serving."""
        self._server.shutdown()
        self._server.server_close()

    def wait(self) -> None:
        """Serve until interrupted (Ctrl-C)."""
        self._thread.join()

    def _frames(self, start: int) -> dict[str, Any]:
        """Frames ``start`` onwards as one block (``done`` once the replay is ready)."""
        with self._lock:
            blocks = self._blocks[start:]
            done = self._replay is not None
        if not blocks:
            return {"done": done}
        joined: dict[str, Any] = {"done": done}
        joined["t"] = _join([b["t"] for b in blocks])
        joined["com"] = _join([b["com"] for b in blocks])
        for who in ("body", "ghost"):
            if blocks[0][who] is not None:
                joined[who] = {k: _join([b[who][k] for b in blocks]) for k in ("pos", "quat")}
        return joined

    def _answer(self, request: BaseHTTPRequestHandler) -> None:
        url = urllib.parse.urlsplit(request.path)
        if url.path == "/":
            with self._lock:
                body, kind = self._page, "text/html; charset=utf-8"
        elif url.path == "/frames":
            query = urllib.parse.parse_qs(url.query)
            try:
                start = max(0, int(query.get("from", ["0"])[0]))
            except ValueError:
                request.send_error(400, "from= must be an integer")
                return
            body, kind = json.dumps(self._frames(start)).encode(), "application/json"
        elif url.path == "/replay" and self._replay is not None:
            body, kind = self._replay, "text/html; charset=utf-8"
        elif url.path == "/favicon.ico":
            request.send_response(204)
            request.end_headers()
            return
        else:
            request.send_error(404)
            return
        request.send_response(200)
        request.send_header("Content-Type", kind)
        request.send_header("Content-Length", str(len(body)))
        request.send_header("Cache-Control", "no-store")
        request.end_headers()
        request.wfile.write(body)


def _join(parts: list[str]) -> str:
    """Base64 blocks of float32 joined into one (each block decoded, then re-encoded)."""
    import base64

    raw = b"".join(base64.b64decode(p) for p in parts)
    return base64.b64encode(raw).decode("ascii")
