"""The DCM stabilizer's log: the signals it records each tick, side by side in one row."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["LOG_COLUMNS", "LOG_KEYS", "LOG_WIDTH", "split_log"]

#: The logged signals (arrays of :meth:`ezr.control.dcm.DcmStabilizer.log`), by name:
#: shape per tick, in the order a tick writes them.
LOG_KEYS: dict[str, tuple[int, ...]] = {
    "dcm_ref": (2,),
    "dcm": (2,),
    "zmp_desired": (2,),
    "zmp_estimated": (2,),
    "com_estimated": (3,),
    "com_correction": (2,),
    "foot_height_offset": (2,),
    "ankle_offset": (2, 2),
    "ankle_torque": (2, 2),
    "contact": (2,),
    "foot_offset": (2, 2),
    "reach_scale": (1,),
    "com_adjusted": (2,),
}

#: Columns of each LOG_KEYS signal in the stabilizer's log rows, by name.
LOG_COLUMNS: dict[str, tuple[int, int]] = {}
for _key, _shape in LOG_KEYS.items():
    _start = max((b for _, b in LOG_COLUMNS.values()), default=0)
    LOG_COLUMNS[_key] = (_start, _start + int(np.prod(_shape, dtype=int)))
LOG_WIDTH = max(b for _, b in LOG_COLUMNS.values())


def split_log(rows: NDArray[np.float64]) -> dict[str, NDArray[np.float64]]:
    """The signals of the log ``rows`` (one per tick) by name, shaped as :data:`LOG_KEYS`."""
    return {key: rows[:, a:b].reshape(rows.shape[0], *LOG_KEYS[key]).copy()
            for key, (a, b) in LOG_COLUMNS.items()}  # fmt: skip
