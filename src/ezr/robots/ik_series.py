"""A pattern's joint motion solved a stretch of samples at a time.

:meth:`ezr.robots.ik.CoMIK.series` and :meth:`ezr.robots.leg_ik.LegIK.series` set up the
series solve of :meth:`~ezr.robots.ik_protocol.InverseKinematics.solve_pattern` (its
targets and headings for every sample) and :meth:`IKSeries.solve` solves the next
stretch of it, each sample warm-started from the samples before as in the whole solve
(the compiled series solves carry their last solutions over): the stretches together
are the whole solve's rows, to the bit. An online replan (:mod:`ezr.control.replan`)
solves its plan's joint motion so, as the control ticks come to it.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ezr.robots import heading as _heading
from ezr.robots.heading import checked_pitch, checked_targets, checked_yaw, pelvis_pose
from ezr.robots.ik_protocol import IKResult

if TYPE_CHECKING:
    from ezr.robots.ik import CoMIK
    from ezr.robots.leg_ik import LegIK

__all__ = ["IKSeries", "comik_series", "legik_series"]

_FloatArray = NDArray[np.float64]


class IKSeries:
    """The joint motion of a pattern's samples, solved a stretch at a time.

    Args:
        t: (N,) the samples' times [s].
        rows: solves the samples of a slice, the ones before it solved.
    """

    def __init__(self, t: _FloatArray, rows: Callable[[slice], IKResult]) -> None:
        self.t = t
        self.done = 0
        self._rows = rows

    @property
    def n(self) -> int:
        """The pattern's samples."""
        return int(self.t.shape[0])

    def solve(self, stop: int) -> IKResult:
        """The samples from :attr:`done` to ``stop`` (at most the last).

        Raises:
            KinematicsError: a sample is unreachable or singular; the series stops there.
        """
        rows = slice(self.done, min(max(stop, self.done), self.n))
        result = self._rows(rows)
        self.done = rows.stop
        return result


def comik_series(
    ik: CoMIK,
    t: ArrayLike,
    com_pos: ArrayLike,
    foot_left: ArrayLike,
    foot_right: ArrayLike,
    yaw: ArrayLike | None,
    pitch: ArrayLike | None,
) -> IKSeries:
    """:meth:`ezr.robots.ik.CoMIK.series`: each stretch from the two solutions before it."""
    from ezr.robots.ik_kernel import _expand_rows

    times = np.asarray(t, dtype=float)
    n = times.shape[0]
    com, left, right = checked_targets(n, com_pos=com_pos, foot_left=foot_left,
                                       foot_right=foot_right)  # fmt: skip
    targets, heading = _heading.heuristic_targets(
        com, left, right, checked_yaw(yaw, n), checked_pitch(pitch, n)
    )
    start = ik._start(None)
    prior = np.zeros((0, 6))

    def rows(part: slice) -> IKResult:
        nonlocal prior
        q6, iters, sole = ik._run(targets[part], start, times[part], True, None, prior)
        prior = np.vstack([prior, q6])[-2:]
        turned = None if heading is None else heading.rows(part)
        base_pos, base_quat = pelvis_pose(right[part], sole, turned)
        return IKResult(t=times[part], q=_expand_rows(q6, targets[part]), base_pos=base_pos,
                        base_quat=base_quat, iterations=iters)  # fmt: skip

    return IKSeries(times, rows)


def legik_series(
    ik: LegIK,
    t: ArrayLike,
    com_pos: ArrayLike,
    foot_left: ArrayLike,
    foot_right: ArrayLike,
    yaw: ArrayLike | None,
    pitch: ArrayLike | None,
) -> IKSeries:
    """:meth:`ezr.robots.leg_ik.LegIK.series`: each stretch from the solution before it."""
    times = np.asarray(t, dtype=float)
    n = times.shape[0]
    targets, heading = ik._targets(com_pos, foot_left, foot_right, checked_yaw(yaw, n),
                                   checked_pitch(pitch, n))  # fmt: skip
    last = (ik._pelvis_under(targets[0, 0:3]), ik.q_stand[7:].copy())

    def rows(part: slice) -> IKResult:
        nonlocal last
        p, q, iters = ik._solve(targets[part], *last, ik._no_guess_p, ik._no_guess_q,
                                times[part])  # fmt: skip
        if p.shape[0]:
            last = (p[-1].copy(), q[-1].copy())
        turned = None if heading is None else heading.rows(part)
        return ik._assemble(times[part], p, q, iters, turned)

    return IKSeries(times, rows)
