"""How fast a walk went: the steady gait's speed, the start and the stop left out."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

__all__ = ["STEADY_SKIP_STEPS", "steady_speed"]

#: The steady gait leaves out this many steps at each end of the walk (its start and stop).
STEADY_SKIP_STEPS = 2


def steady_speed(
    t: NDArray[np.float64],
    com: NDArray[np.float64],
    com_ref: NDArray[np.float64],
    single_starts: Sequence[float],
    fall_time: float | None = None,
    skip: int = STEADY_SKIP_STEPS,
) -> float | None:
    """CoM travel over the steady steps by their time [m/s].

    The steady steps leave out ``skip`` steps at each end: from the start of single
    support ``skip + 1`` to the start of single support ``n − skip + 1`` of ``n``, a whole
    number of step cycles (each a single and a double support), so that the lateral sway
    cancels. The travel is the measured CoM's displacement along the plan's over that
    window (its length when the plan does not move).

    Args:
        t: (M,) time [s].
        com: (M, 3) measured CoM, world [m].
        com_ref: (M, 3) planned CoM, world [m].
        single_starts: each single support's start, in order [s].
        fall_time: when the robot fell [s] (None: it did not).
        skip: steps left out at each end.

    Returns:
        The speed, or None with fewer than ``2 skip + 1`` steps or a fall before the
        window's end.
    """
    if len(single_starts) < 2 * skip + 1:
        return None
    t0, t1 = single_starts[skip], single_starts[len(single_starts) - skip]
    if (fall_time is not None and fall_time < t1) or t1 > t[-1]:
        return None
    i0, i1 = (int(np.searchsorted(t, x)) for x in (t0, t1))
    planned = com_ref[i1, :2] - com_ref[i0, :2]
    moved = com[i1, :2] - com[i0, :2]
    length = float(np.linalg.norm(planned))
    travel = float(moved @ planned) / length if length > 1e-9 else float(np.linalg.norm(moved))
    return travel / (t1 - t0)
