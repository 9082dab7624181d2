"""A pattern's joint motion solved a stretch of samples at a time.

:meth:`ezr.robots.ik.CoMIK.series` and :meth:`ezr.robots.leg_ik.LegIK.series` set up the
series solve of :meth:`~ezr.robots.ik_protocol.InverseKinematics.solve_pattern` (its
targets and headings for every sample) and
:meth:`IKSeries.solve <ezr.robots.ik_protocol.IKSeries.solve>` solves the next
stretch of it, each sample warm-started from the samples before as in the whole solve
(the compiled series solves carry their last solutions over): the stretches together
are the whole solve's rows, to the bit. An online replan (:mod:`ezr.control.replan`)
solves its plan's joint motion so, as the control ticks come to it.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ezr.robots import heading as _heading
from ezr.robots.heading import checked_pitch, checked_targets, checked_yaw, pelvis_pose
from ezr.robots.ik_protocol import IKResult, IKSeries

if TYPE_CHECKING:
    from ezr.robots.heading import Heading

__all__ = ["CoMIKParts", "LegIKParts", "comik_series", "legik_series"]

_FloatArray = NDArray[np.float64]


class CoMIKParts(Protocol):
    """What the series of :class:`ezr.robots.ik.CoMIK` calls (its series solve)."""

    def _start(self, q0: ArrayLike | None) -> _FloatArray: ...

    def _run(
        self, targets: _FloatArray, q6_start: _FloatArray, t: _FloatArray | None,
        predict: bool, guesses: _FloatArray | None = None, prior: _FloatArray | None = None,
    ) -> tuple[_FloatArray, NDArray[np.int64], _FloatArray]: ...  # fmt: skip


class LegIKParts(Protocol):
    """What the series of :class:`ezr.robots.leg_ik.LegIK` calls (its series solve)."""

    q_stand: _FloatArray
    _no_guess_p: _FloatArray
    _no_guess_q: _FloatArray

    def _targets(self, com_pos: ArrayLike, foot_left: ArrayLike, foot_right: ArrayLike,
                 yaw: _FloatArray | None = None, pitch: _FloatArray | None = None,
                 ) -> tuple[_FloatArray, Heading | None]: ...  # fmt: skip

    def _pelvis_under(self, com: _FloatArray) -> _FloatArray: ...

    def _solve(self, targets: _FloatArray, p0: _FloatArray, q0: _FloatArray, gp: _FloatArray,
               gq: _FloatArray, t: _FloatArray | None,
               ) -> tuple[_FloatArray, _FloatArray, NDArray[np.int64]]: ...  # fmt: skip

    def _assemble(self, t: _FloatArray, p: _FloatArray, q: _FloatArray,
                  iters: NDArray[np.int64], heading: Heading | None) -> IKResult: ...  # fmt: skip


def comik_series(
    ik: CoMIKParts,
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
    ik: LegIKParts,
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
