"""The standing keyframe of a model, computed with the CoM-based IK."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ezr.errors import SimulationError
from ezr.robots.model import HIP_HEIGHT_STAND_M, load_model

if TYPE_CHECKING:
    import mujoco

__all__ = ["compute_stand_qpos"]


def compute_stand_qpos(
    model: mujoco.MjModel | None = None, hip_height_m: float = HIP_HEIGHT_STAND_M
) -> NDArray[np.float64]:
    """The ``stand`` keyframe: knees bent, feet flat at x=0, y=±hip/2, CoM over their middle.

    Solves the CoM-based IK for the CoM height whose hip height is ``hip_height_m`` (a
    secant iteration on the CoM height). Used to write the keyframe into ``mari3.xml``.

    Args:
        model: the model (the bare robot when omitted).
        hip_height_m: pelvis / hip joint height above the floor [m].

    Returns:
        (20,) ``qpos``: pelvis position, identity quaternion and the 13 joint angles.
    """
    from ezr.robots.ik import CoMIK

    ik = CoMIK(model if model is not None else load_model(scene=False))
    ik.q_stand = np.asarray(
        [0.0, 0.0, -0.4, 0.8, -0.4, 0.0, 0.0, 0.0, -0.4, 0.8, -0.4, 0.0, 0.0]
    )  # a bent-knee start, independent of the keyframe being computed
    _, right0, left0 = ik.com_and_soles(ik.q_stand)
    half = 0.5 * (left0[1] - right0[1])

    def hip_height(com_z: float) -> tuple[float, NDArray[np.float64]]:
        q, _ = ik.solve([0.0, half, com_z], [0.0, 2.0 * half, 0.0])
        _, right, _ = ik.com_and_soles(q)
        return float(-right[2]), q

    z0, z1 = 0.5, 0.55
    h0, _ = hip_height(z0)
    h1, q = hip_height(z1)
    for _ in range(30):
        if abs(h1 - hip_height_m) < 1e-12:
            break
        z0, z1, h0 = z1, z1 + (hip_height_m - h1) * (z1 - z0) / (h1 - h0), h1
        h1, q = hip_height(z1)
    else:
        raise SimulationError(f"no standing posture with hip_height_m={hip_height_m}")
    _, right, _ = ik.com_and_soles(q)
    return np.concatenate([[-right[0], -half - right[1], -right[2]], [1.0, 0.0, 0.0, 0.0], q])
