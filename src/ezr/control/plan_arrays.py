"""The plan as the stabilizer's compiled kernels read it: a named group of arrays."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

__all__ = ["PlanArrays"]


class PlanArrays(NamedTuple):
    """The plan at the control ticks (the reference, or as the step adjustment shifted it).

    Attributes:
        dcm: (K, 2) DCM, world [m].
        zmp: (K, 2) ZMP, world [m].
        com: (K, 3) CoM, world [m].
        foot_left: (K, 3) left sole center, world [m].
        foot_right: (K, 3) right sole center, world [m].
    """

    dcm: NDArray[np.float64]
    zmp: NDArray[np.float64]
    com: NDArray[np.float64]
    foot_left: NDArray[np.float64]
    foot_right: NDArray[np.float64]
