"""Heading keeping: the soles' headings the online IK is given, every tick.

A push that spins the robot on its support foot turns the whole robot with that foot;
an IK that keeps targeting the plan's headings then puts every later footstep turned by
the same error, and nothing brings the heading back (a 240 N push left the walk 27-34°
off). So, as for positions, the IK is told where the feet are and where they should go
in the world:

* the support foot is targeted at its estimated heading, so that the IK's frame is the
  world as the robot stands in it, and the pelvis turns with it: the support hip's yaw
  is the plan's all through single support (with the pelvis at the mean of the feet, a
  support foot that turned on the floor moved the pelvis, whose hip yaw then turned the
  foot further: a 240 N push set the heading oscillating until the robot fell);
* in double support both feet are targeted at their headings as the phase began, and
  the pelvis turns smoothly to their mean;
* the swing foot starts from its estimated heading at lift-off, ``e`` off the plan's,
  and follows the plan's heading plus ``e − clip(e, ±heading_max_rad) σ(s)`` (``σ`` the
  plan's smoothstep of the phase ``s``): it lands on the plan's heading in the world
  when ``|e|`` is within ``heading_max_rad``, and the next single support stands there;
* every target is continuous: a phase starts from the pelvis's error of the last tick.

Headings are unwrapped against the plan's (a heading of 179° and one of −179° are 2°
apart).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from ezr.control.phases import phases
from ezr.control.records import Reference

__all__ = ["HeadingKeeper"]

_FloatArray = NDArray[np.float64]


def _near(angle: float, reference: float) -> float:
    """``angle`` plus the whole turns that bring it within π of ``reference`` [rad]."""
    return reference + (angle - reference + math.pi) % (2.0 * math.pi) - math.pi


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
        # Each foot's heading error at the start of the phase, held through it [rad].
        self._held = np.zeros(2)
        # The pelvis's heading error at the start of the phase [rad].
        self._pelvis_error = 0.0
        self.out = np.zeros(3)

    def __call__(self, k: int, sole_yaw: _FloatArray) -> _FloatArray:
        """(3,) the heading targets of tick ``k`` from the feet's estimated headings [rad]."""
        plan, out, held = self.planned[k], self.out, self._held
        first, past = self._run[k]
        support = int(self.support[k])
        measured = [_near(float(sole_yaw[i]), plan[1 + i]) - plan[1 + i] for i in range(2)]
        s = (k - first) / max(past - 1 - first, 1)
        turned = s * s * s * (10.0 - 15.0 * s + 6.0 * s * s)  # the plan's smoothstep
        if k == first:  # a phase begins: the feet's errors, and the pelvis's
            held[0], held[1] = measured
            self._pelvis_error = out[0] - self.planned[max(k - 1, 0), 0] if k else 0.0
        if support == 0:
            out[1], out[2] = plan[1] + held[0], plan[2] + held[1]
            mean = 0.5 * (held[0] + held[1])
            pelvis = self._pelvis_error + (mean - self._pelvis_error) * turned
        else:
            stance = support - 1  # 0 left, 1 right
            swing = 1 - stance
            error = held[swing]
            correction = min(max(error, -self.max_rad), self.max_rad)
            out[1 + stance] = plan[1 + stance] + measured[stance]
            out[1 + swing] = plan[1 + swing] + error - correction * turned
            # The pelvis turns with the stance foot: its hip yaw is the plan's all through.
            pelvis = measured[stance] + self._pelvis_error - held[stance]
        out[0] = plan[0] + pelvis
        return out
