"""Swing-foot trajectories: foot flat, from one footstep to the next.

The horizontal motion follows the quintic smoothstep ``σ(s) = 10s³ − 15s⁴ + 6s⁵`` of the
phase ``s = τ/T``. The height rises to ``h`` during the first ``rise`` fraction of the
swing, holds it, and comes down during the last ``rise`` fraction, each with the same
smoothstep; ``rise = 0.5`` gives a single bump. Position, velocity and acceleration are
continuous, and velocity and acceleration are zero at lift-off and touch-down.

A short rise clears the floor quickly: with the cubic onset that zero velocity and
acceleration impose, a swing foot spends ``∝ rise`` of the phase within a millimetre of
the floor, where a compliant robot (and a soft contact model) still touches it.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ezr.planning.sampling import smoothstep_samples, swing_samples

__all__ = ["smoothstep", "swing_trajectory"]


def smoothstep(u: ArrayLike) -> NDArray[np.float64]:
    """(3, ...) value, first and second derivative of ``10u³ − 15u⁴ + 6u⁵`` on [0, 1].

    ``u`` is clipped to [0, 1]; the kernel is :func:`ezr.planning.sampling.smoothstep_samples`.
    """
    u = np.asarray(u, dtype=float)
    out: NDArray[np.float64] = smoothstep_samples(np.ascontiguousarray(u.ravel()))
    return out.reshape((3, *u.shape))


def swing_trajectory(
    start: ArrayLike,
    end: ArrayLike,
    height: float,
    duration: float,
    tau: ArrayLike,
    rise: float = 0.5,
) -> NDArray[np.float64]:
    """Sole-center position of the swing foot.

    Args:
        start: (3,) sole center at lift-off, world frame [m].
        end: (3,) sole center at touch-down, world frame [m].
        height: peak height of the sole above the straight line between them [m].
        duration: swing time T [s].
        tau: (N,) local times in [0, T] [s].
        rise: fraction of the swing spent lifting (and, at the end, lowering) the
            foot, in (0, 0.5].

    Returns:
        (N, 3, 3): position, velocity and acceleration (axis 1) of the sole center
        [m, m/s, m/s²].
    """
    if not 0.0 < rise <= 0.5:
        raise ValueError(f"rise={rise} must be in (0, 0.5]")
    p0 = np.asarray(start, dtype=float).reshape(3)
    p1 = np.asarray(end, dtype=float).reshape(3)
    times = np.ascontiguousarray(tau, dtype=float).ravel()
    out: NDArray[np.float64] = swing_samples(p0, p1, float(height), float(duration), times,
                                             float(rise))  # fmt: skip
    return out
