"""The CoM height along a single support: constant, or rising over the support foot.

The paper holds the CoM at a constant height ``z``; its spherical coordinates do not need
it (``r = z secθ secφ`` for any ``z(t)``). ``[gait] com_height_profile`` chooses:

* ``constant`` (the default): ``z = com_height_m`` throughout, the paper's walk.
* ``stance_rise``: in each single support of duration ``T`` the CoM rises by
  ``com_rise_m`` over the support foot and comes back down, ``z = z_c + Δ b(τ/T)`` with the
  bump ``b(s) = 64 s³ (1 − s)³`` (1 at mid-phase; value, first and second derivatives 0 at
  both ends), and every double support is at ``z_c`` = ``com_height_m``. The joins stay C²
  in the height as in the horizontal motion. A positive rise straightens the support
  knee at mid-stance, as human gait rises over the stance leg; a negative one lowers the
  CoM there.

The bump's second derivative lies in [−24, 19.2]: the vertical acceleration of a rise
``Δ > 0`` is ``−24 Δ / T²`` at mid-phase. The feet must keep pressing on the floor, and the
ZMP equations divide by ``g + z̈``: :meth:`ezr.params.GaitParams.check_rise` asks
``g + z̈ ≥ g / 2`` everywhere (:data:`MIN_LOAD_SHARE`), which bounds the rise at ``g T² / 48``
(1.3 cm at T = 0.25 s, 3.3 cm at 0.4 s) and a dip at ``g T² / 38.4``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ezr.params import GaitParams
from ezr.params.gait import MIN_LOAD_SHARE, rise_limit

__all__ = ["MIN_LOAD_SHARE", "bump", "rise_limit", "stance_height"]


def bump(s: ArrayLike) -> NDArray[np.float64]:
    """(3, len(s)) ``b(s) = 64 s³ (1 − s)³`` and its first two derivatives in ``s``."""
    s = np.asarray(s, dtype=np.float64)
    u = 1.0 - s
    return np.stack(
        [
            64.0 * s**3 * u**3,
            192.0 * s**2 * u**2 * (u - s),
            384.0 * s * u * (1.0 - 5.0 * s + 5.0 * s * s),
        ]
    )


def stance_height(
    gait: GaitParams, com_height: float, duration_s: float, dt: float, n: int
) -> NDArray[np.float64] | None:
    """The CoM height over one single support at every half step, or None if constant.

    Args:
        gait: its ``com_height_profile`` and ``com_rise_m``.
        com_height: ``z_c``, the height at both ends [m].
        duration_s: the phase's duration ``T`` [s].
        dt: the integration step [s].
        n: the phase's steps (``T / dt``).

    Returns:
        (2n + 1, 3) ``(z, ż, z̈)`` at ``τ = k dt / 2``, k = 0 … 2n [m, m/s, m/s²]: the RK4
        stages' heights (even rows are the samples).
    """
    if gait.com_height_profile == "constant" or gait.com_rise_m == 0.0:
        return None
    tau = np.arange(2 * n + 1) * (0.5 * dt)
    b, db, ddb = bump(tau / duration_s)
    rise = gait.com_rise_m
    return np.column_stack(
        [com_height + rise * b, rise * db / duration_s, rise * ddb / duration_s**2]
    )
