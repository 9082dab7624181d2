"""Video of a closed-loop run (offscreen, camera following the pelvis) and the viewer."""

from __future__ import annotations

import copy
import functools
import math
import os
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ezr.errors import SimulationError
from ezr.io import Aborted, abort_requested
from ezr.pattern import Pattern
from ezr.sim.gl import note_context
from ezr.sim.loop import Stabilizer, _ClosedLoop

if TYPE_CHECKING:
    import mujoco

__all__ = ["FrameClock", "FrameRecorder", "mp4_writes", "view", "write_video"]


class FrameClock:
    """When a video's frames are due: at the first tick, then every ``1 / fps`` of walk."""

    def __init__(self, fps: float) -> None:
        self._period = 1.0 / fps
        self._next_t = -math.inf

    def due(self, t: float) -> bool:
        """Whether a frame is due at time ``t`` [s] (then the next one is counted from it)."""
        if t + 1e-9 < self._next_t:
            return False
        self._next_t = (t if self._next_t == -math.inf else self._next_t) + self._period
        return True


class _Video:
    """Offscreen frames of a camera tracking the pelvis, streamed to MP4 (GIF fallback)."""

    def __init__(
        self,
        model: mujoco.MjModel,
        path: Path,
        fps: float,
        width: int = 640,
        height: int = 360,
        fallback: bool = True,
    ) -> None:
        import mujoco

        if fps <= 0:
            raise SimulationError(f"video_fps={fps} must be > 0")
        width = min(width, int(model.vis.global_.offwidth))
        height = min(height, int(model.vis.global_.offheight))
        # A copy for rendering, without multisample anti-aliasing: in software (llvmpipe)
        # 4x MSAA makes a 640x360 frame 29-32 ms instead of 13 ms; the simulated model is
        # not touched.
        render_model = copy.copy(model)
        render_model.vis.quality.offsamples = 0
        note_context()
        try:
            self.renderer = mujoco.Renderer(render_model, height=height, width=width)
        except Exception as exc:
            raise SimulationError(
                f"cannot render offscreen ({exc}); set MUJOCO_GL=egl or osmesa"
            ) from exc
        # Shadows and the floor's reflection make a software-rendered (llvmpipe) frame
        # ~5x slower (150 ms against 30 ms at 640x360); they are visual only.
        self.renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = False
        self.renderer.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = False
        # A camera that looks at the pelvis in every frame (set explicitly rather than
        # MuJoCo's tracking mode, which keeps the offset of an initial look-at point).
        self.pelvis = model.body("pelvis").id
        self.camera = mujoco.MjvCamera()
        self.camera.type = mujoco.mjtCamera.mjCAMERA_FREE
        self.camera.distance = 2.8
        self.camera.azimuth = 135.0
        self.camera.elevation = -12.0
        self.fps = float(fps)
        self.clock = FrameClock(self.fps)
        self.target = path
        self.path = path
        self.tmp = path.with_name(f".{path.stem}-partial{path.suffix}")
        self.writer: Any = None
        self.frames = 0
        self.fallback = fallback  # a GIF where MP4 writing fails (else an error)
        self._open(path.suffix.lower() != ".gif")

    def _open(self, mp4: bool) -> None:
        import imageio.v2 as imageio

        if mp4:
            try:
                self.path = self.target.with_suffix(".mp4")
                self.tmp = self.path.with_name(f".{self.path.stem}-partial.mp4")
                # ffmpeg writes to our stderr: "quiet", or a signal to the process group
                # (which stops ffmpeg too) prints its complaints beside our one line.
                self.writer = imageio.get_writer(
                    self.tmp, fps=self.fps, codec="libx264", quality=7, macro_block_size=8,
                    format="FFMPEG", ffmpeg_log_level="quiet",
                )  # fmt: skip
                return
            except Exception as exc:
                if not self.fallback:
                    raise SimulationError(
                        f"writing video {str(self.path)!r} failed: {exc}"
                    ) from exc
                print(f"ezr: MP4 writing failed ({exc}); writing a GIF instead", file=sys.stderr)
        self.path = self.target.with_suffix(".gif")
        self.tmp = self.path.with_name(f".{self.path.stem}-partial.gif")
        self.writer = imageio.get_writer(self.tmp, duration=1000.0 / self.fps, loop=0)

    def maybe_frame(self, data: mujoco.MjData, t: float) -> None:
        """Render a frame if one is due at time ``t`` [s]."""
        if self.clock.due(t):
            self.frame(data)

    def frame(self, data: mujoco.MjData) -> None:
        """Render ``data`` as the next frame."""
        pelvis = data.xpos[self.pelvis]
        com = data.subtree_com[self.pelvis]
        # Framed by the robot's size (MARI-3: look-at height 0.5 m, distance 2.8 m).
        self.camera.lookat[:] = (pelvis[0], pelvis[1], 0.9 * com[2])
        self.camera.distance = 5.0 * com[2]
        self.renderer.update_scene(data, camera=self.camera)
        frame = self.renderer.render()
        try:
            self.writer.append_data(frame)
        except Exception as exc:
            if abort_requested():  # the encoder was stopped by the same signal as we were
                raise Aborted("terminated while writing the video") from None
            if self.frames == 0 and self.path.suffix == ".mp4" and self.fallback:
                self._discard()
                self._open(False)
                self.writer.append_data(frame)
            else:
                raise SimulationError(f"writing video {str(self.path)!r} failed: {exc}") from exc
        self.frames += 1

    def _discard(self) -> None:
        try:
            self.writer.close()
        except Exception:
            pass
        self.tmp.unlink(missing_ok=True)

    def close(self, keep: bool) -> Path | None:
        """Finish the file; move it into place when ``keep``; return its path."""
        self.renderer.close()
        if not keep or self.frames == 0:
            self._discard()
            return None
        try:
            self.writer.close()
        except Exception as exc:
            self.tmp.unlink(missing_ok=True)
            if abort_requested():
                raise Aborted("terminated while writing the video") from None
            raise SimulationError(f"writing video {str(self.path)!r} failed: {exc}") from exc
        os.replace(self.tmp, self.path)
        return self.path


class FrameRecorder:
    """The poses of a video's frames, recorded as a walk is simulated, rendered after it.

    A frame is due at the same times as a video's rendered during the walk
    (:class:`FrameClock`); :func:`write_video` renders them, e.g. in another process while this
    one goes on.
    """

    def __init__(self, fps: float) -> None:
        if fps <= 0:
            raise SimulationError(f"video_fps={fps} must be > 0")
        self.fps = float(fps)
        self._clock = FrameClock(self.fps)
        self._qpos: list[Any] = []

    def maybe_frame(self, data: mujoco.MjData, t: float) -> None:
        """Record the pose if a frame is due at time ``t`` [s]."""
        if self._clock.due(t):
            self._qpos.append(data.qpos.copy())

    def poses(self) -> NDArray[np.float64]:
        """(K, nq) the recorded poses."""
        return np.array(self._qpos)


def write_video(robot: str, qpos: NDArray[np.float64], path: Path, fps: float) -> Path | None:
    """Render recorded poses of ``robot`` on its floor into the MP4 video ``path``.

    Each pose's kinematics are computed from its ``qpos`` on the packaged scene (a frame
    rendered during the simulation shows those of the time step before). No GIF is
    written instead where MP4 writing fails (the caller named the file): it is an error.

    Returns:
        ``path``, or None for no poses (no file).

    Raises:
        SimulationError: no offscreen rendering, or the video could not be written.
    """
    import mujoco

    from ezr.robots.model import load_model

    model = load_model(scene=True, robot=robot)
    data = mujoco.MjData(model)
    video = _Video(model, path, fps, fallback=False)
    written = False
    try:
        for row in qpos:
            data.qpos[:] = row
            mujoco.mj_forward(model, data)
            video.frame(data)
        written = True
    finally:
        out = video.close(keep=written)
    return out


@functools.cache
def mp4_writes() -> bool:
    """Whether this process can write MP4 (imageio's ffmpeg runs); checked once."""
    import subprocess

    try:
        import imageio_ffmpeg

        exe = imageio_ffmpeg.get_ffmpeg_exe()
        subprocess.run([exe, "-version"], check=True, capture_output=True, timeout=30)
    except Exception:
        return False
    return True


def _has_display() -> bool:
    if sys.platform in ("darwin", "win32"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def view(
    pattern: Pattern,
    *,
    model: mujoco.MjModel | None = None,
    stabilizer: Stabilizer | None = None,
) -> None:
    """Replay the closed loop in real time in the interactive MuJoCo viewer.

    The same physics as :func:`simulate` (nothing is measured); the replay stops at the
    end of the walk plus the standing tail, at a fall, or when the window is closed.

    Raises:
        SimulationError: no display is available, or the viewer cannot open.
    """
    if not _has_display():
        raise SimulationError(
            "no display: the viewer needs an X11 or Wayland session (DISPLAY is unset); "
            "use the video instead"
        )
    import mujoco.viewer

    loop = _ClosedLoop(pattern, model, stabilizer)
    try:
        handle = mujoco.viewer.launch_passive(loop.model, loop.data)
    except Exception as exc:
        raise SimulationError(f"no display: the viewer cannot open ({exc})") from exc
    with handle as viewer:
        viewer.cam.type = mujoco.mjtCamera.mjCAMERA_TRACKING
        viewer.cam.trackbodyid = loop.pelvis
        viewer.cam.distance = 2.4
        start = time.perf_counter()
        for k in range(len(loop)):
            if not viewer.is_running():
                break
            loop.step()
            loop.finish_step()
            if loop.data.site_xmat[loop.torso_site][8] < loop.cos_tilt:
                break
            viewer.sync()
            ahead = (loop.t[k] - loop.t[0]) - (time.perf_counter() - start)
            if ahead > 0:
                time.sleep(ahead)
