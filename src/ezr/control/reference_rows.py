"""Writing a replanned plan's rows into the stabilizer's reference, in place.

:class:`ezr.control.replan.Replanner` plans from a touch-down tick ``k0`` on and writes
the plan's rows over the reference's from that tick (:func:`splice`, :func:`write_motion`),
through the end of a given number of single supports (:func:`plan_window`). A one-body
replan's joint motion is written as the control ticks come to it (:class:`MotionRows`,
solved a stretch at a time by :mod:`ezr.robots.ik_series`): before every tick the
reference holds it :data:`AHEAD_TICKS` ticks ahead, all that the stabilizer's tables read
(:mod:`ezr.control.plan_dynamics`, chunks of :data:`~ezr.control.plan_dynamics.CHUNK_TICKS`
rows and two of margin).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ezr.control.plan_dynamics import CHUNK_TICKS
from ezr.pattern import SUPPORT_DOUBLE

if TYPE_CHECKING:
    from ezr.control.records import Reference
    from ezr.pattern import Pattern
    from ezr.robots.ik_protocol import IKSeries

__all__ = ["AHEAD_TICKS", "Motion", "MotionRows", "plan_window", "splice", "write_motion"]

_FloatArray = NDArray[np.float64]
#: A plan's joint motion: joint angles, pelvis position and orientation (w, x, y, z).
Motion = tuple[_FloatArray, _FloatArray, _FloatArray]
#: Ticks past the current one whose joint motion the reference holds before the tick runs.
AHEAD_TICKS = CHUNK_TICKS + 4


@dataclass
class MotionRows:
    """A plan's joint motion, written into the reference a stretch at a time.

    Attributes:
        series: the motion's series solve; its first sample is tick :attr:`tick`.
        tick: the reference tick of the series' first sample (moved by step timing holds
            while its samples are not yet written).
    """

    series: IKSeries
    tick: int

    def write(self, ref: Reference, upto: int) -> bool:
        """Write its rows through tick ``upto`` (a chunk at least); whether rows remain.

        Raises:
            KinematicsError: a sample is out of the legs' reach; its rows are not written.
        """
        start = self.series.done
        if upto + 1 - self.tick > start:
            part = self.series.solve(max(upto + 1 - self.tick, start + CHUNK_TICKS))
            write_motion(ref, (part.q, part.base_pos, part.base_quat), self.tick + start,
                         part.t.shape[0], False)  # fmt: skip
        return self.series.done < self.series.n


def plan_window(ref: Reference, k0: int, steps: int, final: bool) -> int:
    """Ticks from ``k0`` through the end of the ``steps``-th single support (all if final)."""
    n = ref.t.shape[0]
    if final:
        return n - k0
    support = np.asarray(ref.support[k0:])
    ends = np.flatnonzero((support[:-1] != SUPPORT_DOUBLE) & (support[1:] == SUPPORT_DOUBLE))
    return int(ends[steps - 1]) + 1 if ends.size >= steps else n - k0


def splice(ref: Reference, pattern: Pattern, k0: int, rows: slice, final: bool) -> None:
    """Write ``rows`` of the new plan (all but its joint motion) into the reference.

    The plan's first row is tick ``k0``; with ``final`` and the plan's last row, that
    row is held through the reference's end (standing after the walk).
    """
    into = slice(k0 + rows.start, k0 + rows.stop)
    hold = final and rows.stop >= len(pattern)
    arrays = (
        (ref.com, pattern.com_pos), (ref.com_vel, pattern.com_vel), (ref.zmp, pattern.zmp_ref),
        (ref.foot_left, pattern.foot_left), (ref.foot_right, pattern.foot_right),
        (ref.yaw, pattern.headings), (ref.pitch, pattern.pitches),
    )  # fmt: skip
    for target, values in arrays:
        if target is None:
            continue
        target[into] = np.asarray(values)[rows]
        if hold:
            target[into.stop :] = np.asarray(values)[-1]


def write_motion(ref: Reference, motion: Motion, k0: int, m: int, hold: bool) -> None:
    """Write ``m`` rows of a joint motion into the reference from tick ``k0`` on.

    With ``hold``, its last row is held through the reference's end.
    """
    q, base_pos, quat = (np.asarray(a) for a in motion)
    quat = quat / np.linalg.norm(quat, axis=1, keepdims=True)
    for target, values in ((ref.q, q), (ref.base_pos, base_pos), (ref.base_quat, quat)):
        target[k0 : k0 + m] = values[:m]
        if hold:
            target[k0 + m :] = values[m - 1]
