"""How the CoP and the body sway within each step: the CoP's sweep and the body's twist.

The paper's claims are about the torso's fluctuation and the body's twists; what drives
the torso's roll in simulation is the CoP moving across the support sole. Two measures
over the steady walk (:meth:`ezr.sim.result.SimulationResult.steady_mask`):

* ``cop_sweep_lateral_m``, ``cop_sweep_sagittal_m``: in each single support, the
  measured ZMP's range (largest minus smallest) across and along the support sole, in
  its frame, :data:`JOIN_MARGIN_S` in from each end of the phase (the transfers'
  transients left out); the median over the steady steps. Every plan holds the
  reference constant there, or moving at a constant rate (heel-to-toe), so a constant
  reference's sweep is zero.
* ``torso_twist_pp_deg``: the torso's yaw about the plan's heading (the pelvis heading
  the feet set), peak to peak over the steady walk: the body twisting on its legs.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np
from numpy.typing import NDArray

__all__ = ["JOIN_MARGIN_S", "Run", "sway_metrics"]

#: How far from each end of a single support the CoP's sweep is read [s].
JOIN_MARGIN_S = 0.02


class Run(Protocol):
    """What the measures read of a run (:class:`ezr.sim.result.SimulationResult`'s)."""

    t: NDArray[np.float64]
    zmp_support: NDArray[np.float64]
    torso_yaw: NDArray[np.float64]
    heading_ref: NDArray[np.float64]

    def single_support_intervals(self) -> list[tuple[float, float, int]]:
        """The planned single supports as (t_start, t_end, foot) [s]."""
        ...


def sway_metrics(result: Run, steady: NDArray[np.bool_]) -> dict[str, float | None]:
    """``torso_twist_pp_deg``, ``cop_sweep_lateral_m`` and ``cop_sweep_sagittal_m``.

    ``steady``: (M,) the samples of the steady walk. A sweep is None where no steady
    single support has a measured ZMP throughout (a fall, no contact).
    """
    sweeps = []
    for start, end, _ in result.single_support_intervals():
        inner = (result.t >= start + JOIN_MARGIN_S) & (result.t <= end - JOIN_MARGIN_S)
        inner &= steady
        zmp = result.zmp_support[inner]
        if zmp.shape[0] > 1 and np.all(np.isfinite(zmp)):
            sweeps.append(np.ptp(zmp, axis=0))
    twist = np.degrees(np.unwrap(result.torso_yaw) - result.heading_ref)
    median = np.median(np.array(sweeps), axis=0) if sweeps else None
    return {
        "torso_twist_pp_deg": float(np.ptp(twist[steady])) if steady.any() else 0.0,
        "cop_sweep_lateral_m": None if median is None else float(median[1]),
        "cop_sweep_sagittal_m": None if median is None else float(median[0]),
    }
