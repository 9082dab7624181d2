"""Offscreen renderings of the model in given poses (MuJoCo, ``MUJOCO_GL=egl`` on CPUs)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ezr.errors import SimulationError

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
) -> list[NDArray[np.uint8]]:
    """Render the model at each row of ``qpos`` (kinematics only, no physics).

    Args:
        model: the scene model.
        qpos: (K, nq) poses.
        width: image width [px].
        height: image height [px].

    Returns:
        K RGB images of shape (height, width, 3).

    Raises:
        SimulationError: no offscreen OpenGL context (set ``MUJOCO_GL=egl``).
    """
    import mujoco

    data = mujoco.MjData(model)
    try:
        renderer = mujoco.Renderer(model, height=height, width=width)
    except Exception as exc:  # MuJoCo raises plain exceptions for GL failures
        raise SimulationError(
            f"offscreen rendering is not available ({exc}); set MUJOCO_GL=egl before "
            "importing mujoco"
        ) from exc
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
            images.append(renderer.render().copy())
    finally:
        renderer.close()
    return images


def save_snapshot_strip(
    images: Sequence[NDArray[np.uint8]], times: Sequence[float], path: str | Path, title: str
) -> Path:
    """Lay rendered frames side by side with their times and save them as one PNG."""
    from ezr.report.plots import _figure, save_figure

    fig, axes = _figure(1, len(images), figsize=(1.6 * len(images), 2.6))
    for ax, img, t in zip(np.atleast_1d(axes), images, times, strict=True):
        ax.imshow(img)
        ax.set_title(f"t = {t:.2f} s", fontsize=8)
        ax.axis("off")
    fig.suptitle(title, fontsize=10)
    return save_figure(fig, path)
