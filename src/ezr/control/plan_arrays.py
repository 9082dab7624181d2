"""The plan as the stabilizer's compiled kernels read it: named arrays in one table."""

from __future__ import annotations

from typing import Any, NamedTuple

import numba
import numpy as np
from numpy.typing import NDArray

__all__ = ["PLAN_DTYPE", "PlanArrays", "plan_views"]

#: One control tick's row of the plan table (:meth:`PlanArrays.table`): the fields of
#: :class:`PlanArrays`, each a row of its array.
PLAN_DTYPE = np.dtype(
    [("dcm", np.float64, (2,)), ("zmp", np.float64, (2,)), ("com", np.float64, (3,)),
     ("foot_left", np.float64, (3,)), ("foot_right", np.float64, (3,))],
    align=True,
)  # fmt: skip


class PlanArrays(NamedTuple):
    """The plan at the control ticks (the reference, or as the step adjustment shifted it).

    The kernels take it as a table (:meth:`table`, a (K,) record array, one dispatch
    step) and read it as this namedtuple of the table's field views (:func:`plan_views`,
    inside them).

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

    def table(self) -> NDArray[np.void]:
        """(K,) a copy of the arrays as one record array of :data:`PLAN_DTYPE`.

        ``table["dcm"]`` and the others are (K, ·) writable views of it.
        """
        table = np.zeros(self.dcm.shape[0], PLAN_DTYPE)
        for name, values in self._asdict().items():
            table[name] = values
        return table


@numba.njit(cache=True)
def plan_views(table: Any) -> PlanArrays:  # pragma: no cover - compiled
    """A plan table's fields as :class:`PlanArrays` of (K, ·) views, in compiled code.

    Args:
        table: (K,) a record array of :data:`PLAN_DTYPE` (:meth:`PlanArrays.table`).
    """
    return PlanArrays(table.dcm, table.zmp, table.com, table.foot_left, table.foot_right)
