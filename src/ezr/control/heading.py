"""Heading keeping (``heading_max_rad`` > 0; off by default): the IK's headings per tick.

A push that spins the robot on its support foot turns the whole robot with that foot;
an IK that keeps the plan's relative headings then puts every later footstep turned by
the same error. Heading keeping turns the swing foot, in the air, back to its planned
heading in the world: with the pelvis ``e`` off its planned heading at lift-off (the
IMU's heading), the swing hip turns the foot by ``−clip(e, ±heading_max_rad) σ(s)`` more
than the plan (``σ`` the plan's smoothstep of the phase ``s``), so it lands on the plan's
heading and the next single support stands there. A swing that starts while the DCM is
off the plan by more than the footstep adjustment's dead band is a recovery step and
corrects nothing. Everything else is the plan's: the support hip keeps its planned yaw,
and in double support both feet keep the plan's relative heading.

Measured after forward pushes (docs: stabilizer, heading keeping) it brings the heading
no closer than the plan's headings and makes some 240 N pushes fall, so it is off by
default; the targets fed back from the feet's estimated headings that were tried first
are listed there.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ezr.control.phases import phases
from ezr.control.records import Reference
from ezr.planning.frames import near

__all__ = ["HeadingKeeper"]

_FloatArray = NDArray[np.float64]


class HeadingKeeper:
    """The IK's heading targets (pelvis, left sole, right sole) per tick.

    Args:
        reference: the plan at the control ticks.
        max_rad: the largest correction of the swing foot beyond the plan's turn [rad].
    """

    def __init__(self, reference: Reference, max_rad: float) -> None:
        n = reference.t.shape[0]
        self.planned = np.zeros((n, 3)) if reference.yaw is None else reference.yaw
        self.support = np.asarray(reference.support)
        self.max_rad = float(max_rad)
        self._run = np.zeros((n, 2), dtype=np.int64)  # each tick's run (first, past-last)
        for a, b in phases(self.support):
            self._run[a:b] = (a, b)
        # The swing foot's heading correction of this single support [rad].
        self._correction = 0.0
        self.out = np.zeros(3)

    def __call__(self, k: int, pelvis_yaw: float, recovering: bool) -> _FloatArray:
        """(3,) the heading targets of tick ``k`` from the IMU's pelvis heading [rad].

        ``recovering``: the DCM is off the plan by more than the footstep adjustment's
        dead band (a swing that starts so corrects nothing: it steps to catch the robot).
        """
        plan, out = self.planned[k], self.out
        first, past = self._run[k]
        support = int(self.support[k])
        out[:] = plan
        if support == 0:
            return out
        if k == first:  # lift-off: the pelvis's heading error, held through the swing
            error = near(pelvis_yaw, plan[0]) - plan[0]
            self._correction = 0.0 if recovering else min(max(error, -self.max_rad), self.max_rad)
        s = (k - first) / max(past - 1 - first, 1)
        turned = s * s * s * (10.0 - 15.0 * s + 6.0 * s * s)  # the plan's smoothstep
        swing = 2 if support == 1 else 1
        out[swing] = plan[swing] - self._correction * turned
        return out
