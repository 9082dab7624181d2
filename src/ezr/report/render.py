"""Offscreen renderings of the model in given poses (MuJoCo, ``MUJOCO_GL=egl`` on CPUs)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ezr.errors import SimulationError
from ezr.sim.gl import note_context

if TYPE_CHECKING:
    import mujoco

__all__ = ["render_poses", "save_snapshot_strip", "side_camera"]


def side_camera(lookat: Sequence[float], distance: float = 2.2) -> mujoco.MjvCamera:
    """A free camera looking at ``lookat`` from the robot's left side (walking to the right)."""
    import mujoco

    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.lookat[:] = lookat
    cam.distance = distance
    cam.azimuth = 90.0
    cam.elevation = -10.0
    return cam


def render_poses(
    model: mujoco.MjModel,
    qpos: NDArray[np.float64],
    *,
    width: int = 320,
    height: int = 400,
    shadows: bool = True,
) -> list[NDArray[np.uint8]]:
    """Render the model at each row of ``qpos`` (kinematics only, no physics).

    Args:
        model: the scene model.
        qpos: (K, nq) poses.
        width: image width [px].
        height: image height [px].
        shadows: with shadows and the floor's reflection; without, a frame renders
            about five times faster on a CPU rasterizer (0.024 against 0.116 s at
            320 × 400 px).

    Returns:
        K RGB images of shape (height, width, 3).

    Raises:
        SimulationError: no offscreen OpenGL context (set ``MUJOCO_GL=egl``).
    """
    import mujoco

    data = mujoco.MjData(model)
    note_context()
    quality = model.vis.quality
    shadow_map = quality.shadowsize
    if not shadows:  # no shadow map to allocate: 0.05-0.08 s of a renderer's 0.16-0.2 s
        quality.shadowsize = 0
    try:
        renderer = mujoco.Renderer(model, height=height, width=width)
    except Exception as exc:  # MuJoCo raises plain exceptions for GL failures
        raise SimulationError(
            f"offscreen rendering is not available ({exc}); set MUJOCO_GL=egl before "
            "importing mujoco"
        ) from exc
    finally:
        quality.shadowsize = shadow_map
    images = []
    try:
        for row in np.atleast_2d(qpos):
            data.qpos[:] = row
            mujoco.mj_forward(model, data)
            com = data.subtree_com[1]
            # Framed by the robot's size: MARI-3's CoM height of 0.56 m gives the look-at
            # height of 0.5 m and the distance of 2.2 m.
            lookat = [com[0], com[1], 0.9 * com[2]]
            renderer.update_scene(data, camera=side_camera(lookat, distance=4.0 * com[2]))
            if not shadows:
                renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0
                renderer.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0
            images.append(renderer.render().copy())
    finally:
        renderer.close()
    return images


def save_snapshot_strip(
    images: Sequence[NDArray[np.uint8]], times: Sequence[float], path: str | Path, title: str
) -> Path:
    """Lay rendered frames side by side with their times and save them as one PNG.

    The frames are joined into one image (a white gap between them) placed pixel for
    pixel on the figure (no resampling: render the frames at the size to show).
    """
    from matplotlib.figure import Figure

    from ezr.io import write_atomic
    from ezr.report.plots import write_png

    height, width = images[0].shape[:2]
    gap = max(width // 20, 2)
    strip = np.full((height, len(images) * (width + gap) - gap, 3), 255, dtype=np.uint8)
    for k, img in enumerate(images):
        strip[:, k * (width + gap) : k * (width + gap) + width] = img
    dpi, title_px, label_px = 100, 36, 22
    fig = Figure(figsize=(strip.shape[1] / dpi, (height + title_px + label_px) / dpi), dpi=dpi)
    fig.figimage(strip, xo=0, yo=0, origin="upper")
    top = height / fig.bbox.height
    for k, t in enumerate(times):
        fig.text((k * (width + gap) + width / 2) / strip.shape[1], top + 0.02, f"t = {t:.2f} s",
                 ha="center", va="bottom", fontsize=8)  # fmt: skip
    fig.suptitle(title, fontsize=10, y=0.98, va="top")
    return write_atomic(path, lambda tmp: write_png(fig, tmp, dpi=dpi))
