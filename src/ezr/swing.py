"""Swing-foot trajectories: foot flat, from one footstep to the next.

The horizontal motion is the quintic smoothstep ``10s³ − 15s⁴ + 6s⁵`` of the phase
``s = τ/T`` and the height is ``h·64·s³(1 − s)³``, which peaks at ``h`` at mid-swing. Both
have zero velocity and acceleration at lift-off and touch-down.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["swing_trajectory"]


def swing_trajectory(
    start: ArrayLike, end: ArrayLike, height: float, duration: float, tau: ArrayLike
) -> NDArray[np.float64]:
    """Sole-center position of the swing foot.

    Args:
        start: (3,) sole center at lift-off, world frame [m].
        end: (3,) sole center at touch-down, world frame [m].
        height: peak height of the sole above the straight line between them [m].
        duration: swing time T [s].
        tau: (N,) local times in [0, T] [s].

    Returns:
        (N, 3, 3): position, velocity and acceleration (axis 1) of the sole center
        [m, m/s, m/s²].
    """
    p0 = np.asarray(start, dtype=float).reshape(3)
    p1 = np.asarray(end, dtype=float).reshape(3)
    s = np.clip(np.asarray(tau, dtype=float) / duration, 0.0, 1.0)
    blend = np.stack(
        [
            10 * s**3 - 15 * s**4 + 6 * s**5,
            (30 * s**2 - 60 * s**3 + 30 * s**4) / duration,
            (60 * s - 180 * s**2 + 120 * s**3) / duration**2,
        ],
        axis=1,
    )
    lift = (
        height
        * 64
        * np.stack(
            [
                s**3 * (1 - s) ** 3,
                (3 * s**2 * (1 - s) ** 3 - 3 * s**3 * (1 - s) ** 2) / duration,
                (6 * s * (1 - s) ** 3 - 18 * s**2 * (1 - s) ** 2 + 6 * s**3 * (1 - s))
                / duration**2,
            ],
            axis=1,
        )
    )
    out = blend[:, :, None] * (p1 - p0)[None, None, :]
    out[:, 0, :] += p0
    out[:, :, 2] += lift
    return out
