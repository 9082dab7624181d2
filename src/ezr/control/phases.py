"""The phases of a walk at the control ticks: their timing table and landing clearance.

The footstep adjustment (:mod:`ezr.control.step_kernel`) reads where each tick is in its
phase from :func:`phase_timing`'s table; the swing height control
(:mod:`ezr.control.feedback_kernel`) its landing clearance from :func:`landing_clearance`.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ezr.control.step_kernel import P_ELAPSED, P_END_SHARE, P_LENGTH, P_NEXT_DS

__all__ = ["CLEARANCE_FULL_DS_S", "landing_clearance", "phase_timing", "phases"]

_FloatArray = NDArray[np.float64]
#: The double support the full landing clearance is for [s]; a shorter one gets a share.
CLEARANCE_FULL_DS_S = 0.2


def landing_clearance(timing: _FloatArray, clearance_m: float) -> _FloatArray:
    """The landing clearance at each tick: ``clearance_m`` scaled by the next double support.

    The clearance makes the swing foot land later, in the double support that follows;
    it must leave that double support time to take the load. So the full clearance is
    for a double support of :data:`CLEARANCE_FULL_DS_S` or longer and a shorter one gets
    its share (2 mm at 0.2 s, 1 mm at 0.1 s: both measured best for their gait, see the
    README).

    Args:
        timing: (K, 4) the phase timing table (:func:`phase_timing`).
        clearance_m: ``landing_clearance_m`` [m].

    Returns:
        (K,) the clearance at each tick [m] (used in single support only).
    """
    next_ds = timing[:, P_NEXT_DS]
    share = np.where(next_ds > 0.0, np.minimum(1.0, next_ds / CLEARANCE_FULL_DS_S), 1.0)
    return clearance_m * share


def phases(support: NDArray[np.int64]) -> list[tuple[int, int]]:
    """The (first, past-the-last) ticks of each run of equal support codes."""
    change = np.flatnonzero(np.diff(support) != 0) + 1
    starts = np.concatenate([[0], change]).astype(int)
    ends = np.concatenate([change, [support.shape[0]]]).astype(int)
    return list(zip(starts.tolist(), ends.tolist(), strict=True))


def phase_timing(support: NDArray[np.int64], dt: float) -> _FloatArray:
    """The footstep adjustment's timing table (:mod:`ezr.control.step_kernel`, ``P_*``).

    Args:
        support: (K,) support per tick: 0 double, 1 left, 2 right.
        dt: tick [s].

    Returns:
        (K, 4): time into the phase, the phase's length, the length of the double
        support that follows a single support (0 if none), and the share of a step's
        offset the ZMP reference has moved by at the end of a double support (1; 0.5
        for a double support no step follows, which ends between the feet) [s, -].
    """
    support = np.asarray(support)
    out = np.zeros((support.shape[0], 4))
    runs = phases(support)
    for i, (a, b) in enumerate(runs):
        out[a:b, P_ELAPSED] = np.arange(b - a) * dt
        out[a:b, P_LENGTH] = (b - a) * dt
        follows = runs[i + 1] if i + 1 < len(runs) else None
        if support[a] != 0:
            if follows is not None and support[follows[0]] == 0:
                out[a:b, P_NEXT_DS] = (follows[1] - follows[0]) * dt
        else:
            out[a:b, P_END_SHARE] = 1.0 if follows is not None else 0.5
    return out
