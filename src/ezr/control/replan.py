"""Velocity commands, replanned online from the estimated state at every touch-down.

A command schedule (:class:`~ezr.control.commands.Commands`: segments of forward,
leftward and turning speed, then a stop) fixes the walk's timing: ``ceil(duration / step
period)`` steps of the gait's single and double supports and a closing step, so the
support sequence is known from the start and the first plan
(:meth:`Replanner.first_pattern`) is the whole schedule's, from standing. At every
touch-down (the first tick of a double support after a step), :class:`Replanner` plans
the next ``horizon_steps`` of the schedule again
(:func:`ezr.planning.footstep_velocity.from_schedule` from the soles where the robot
stands, a closing step after them, and the stop), from the stabilizer's **estimate** of
the CoM position and velocity and of the two soles' poses (never the simulator's state:
it sees the stabilizer's estimator only), with the planner of the config's IAMR mode and
the robot's IK, and writes that plan into the reference from the touch-down on, through
the end of its last full step (a plan's stop is only walked at the end of the schedule);
the stabilizer then refreshes its tables (:meth:`DcmStabilizer.replan`). Every replan's
wall time is kept (:attr:`Replanner.costs_s`): it must fit inside a double support to
run on a robot. A replan that fails (a step out of reach, an IK or shooting failure)
leaves the last plan in place, as a robot's controller would, and is recorded
(:attr:`Replanner.failures`).

A ``multibody`` replan starts its iteration (:func:`ezr.consistency.plan_multibody`)
from the robot's L̇ the reference was planned with at the same ticks (the first plan's,
then each replan's over the rows it wrote), and judges its change over the rows the
stabilizer takes at once (to the next touch-down): the rest, a closing step and a stop
that every replan plans anew, are replanned before they are walked (walked as they are
only if that replan fails), so that judging them would only add passes (on MARI-3's
command walk mostly 3 passes a replan instead of 4). A one-body replan writes its CoM,
ZMP and feet at once and its joint motion as the control ticks come to it
(:class:`~ezr.control.reference_rows.MotionRows`), before every tick
:data:`~ezr.control.reference_rows.AHEAD_TICKS` ahead.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ezr.control.commands import Commands, Segment
from ezr.control.reference_rows import (
    AHEAD_TICKS,
    Motion,
    MotionRows,
    plan_window,
    splice,
    write_motion,
)
from ezr.errors import EzrError
from ezr.params import Config
from ezr.pattern import SUPPORT_DOUBLE, Pattern
from ezr.planning.frames import near

if TYPE_CHECKING:
    import mujoco

    from ezr.control.dcm import DcmStabilizer
    from ezr.control.records import Reference
    from ezr.planning.footstep_list import Foot, Footstep, FootstepPlan
    from ezr.robots.ik_protocol import IKSeries, InverseKinematics

__all__ = ["Replanner"]

_FloatArray = NDArray[np.float64]


@dataclass
class Replanner:
    """Plans a command schedule and replans it at every touch-down (module docstring).

    Args:
        config: the walk's parameters (gait timing, IAMR mode, robot, step limits).
        commands: the schedule.
        ik: the robot's CoM-based IK.
        model: the robot's bare model, for the ``multibody`` mode's iteration.
    """

    config: Config
    commands: Commands
    ik: InverseKinematics
    model: mujoco.MjModel | None = None
    costs_s: list[float] = field(default_factory=list)
    failures: list[tuple[int, str]] = field(default_factory=list)
    _touchdowns: dict[int, int] = field(default_factory=dict)
    _stale: tuple[int, int] | None = None  # rows of the plan the stabilizer has not taken
    # The last plan's rows not yet written: the whole plan (made when they are), its first
    # tick, the rows written, the rows it replaces and whether it is the last.
    _pending: tuple[Callable[[], Pattern], int, int, int, bool] | None = None
    _stabilizer: DcmStabilizer | None = None
    _holds: int = 0  # the stabilizer's step timing holds followed so far
    _steps: int = 0
    # ``multibody``: the robot's L̇ (x, y) the reference was planned with, at every tick.
    _iamr: _FloatArray | None = None
    _rows: MotionRows | None = None  # a one-body replan's joint motion still to write

    # ------------------------------------------------------------------ planning
    def _footsteps(
        self, segments: tuple[Segment, ...], start: tuple[Footstep, Footstep] | None,
        first_support: str | None,
    ) -> FootstepPlan:  # fmt: skip
        from ezr.planning.footstep_velocity import from_schedule

        # The foot that has just landed supports the next step.
        landed = first_support
        return from_schedule(self.config.gait, self.config.footsteps.limits, segments,
                             start=start, first_support=first_support,
                             robot=self.config.robot, landed=landed)  # fmt: skip

    def _pattern(
        self, config: Config, rows: Any, start: _FloatArray | None, solved: int | None = None,
        k0: int = 0, kept: int | None = None,
    ) -> tuple[Pattern, Motion | IKSeries, Callable[[], Pattern]]:  # fmt: skip
        """The plan of ``rows`` from ``start`` at tick ``k0``, its joint motion, the whole plan.

        The joint motion of all its samples when ``solved`` is None (a ``multibody`` plan
        has all of its joint motion), else the series solve of its first ``solved``
        samples, none solved yet (:mod:`ezr.robots.ik_series`); a one-body plan is then
        sampled only so far (:func:`ezr.planning.planner.plan`'s ``upto``), the whole plan
        made by the callable returned (when the next replan fails). A ``multibody`` replan
        (``kept``: the samples written into the reference, None for all) starts its
        iteration from the L̇ the reference was planned with, and judges its change over
        the ``kept`` samples: the rest (the closing step's stop, which every replan plans
        anew) is replanned before it is walked.
        """
        from ezr.consistency import plan_multibody
        from ezr.planning.layout import footstep_layout
        from ezr.planning.planner import plan

        layout = footstep_layout(config, rows, start)
        if config.planner.iamr_mode == "multibody":
            warm = None
            if self._iamr is not None:
                n = layout.timeline.samples()
                warm = np.zeros((n, 2))
                known = self._iamr[k0 : k0 + n]
                warm[: known.shape[0]] = known
            pattern = plan_multibody(config, self.model, layout, warm, kept).pattern
            assert pattern.q is not None and pattern.base_pos is not None
            motion = (pattern.q, pattern.base_pos, np.asarray(pattern.base_quat))
            return pattern, motion, lambda: pattern
        if solved is None:
            pattern = plan(config, layout=layout)
            return pattern, self._motion(pattern, slice(0, None)), lambda: pattern
        pattern = plan(config, layout=layout, upto=solved)
        part = slice(0, solved)
        pitch = None if pattern.pitch is None else pattern.pitch[part]
        series = self.ik.series(pattern.t[part], pattern.com_pos[part], pattern.foot_left[part],
                                pattern.foot_right[part], yaw=pattern.headings[part],
                                pitch=pitch)  # fmt: skip
        return pattern, series, lambda: plan(config, layout=layout)

    def _motion(self, pattern: Pattern, rows: slice, guess: Any = None) -> Motion:
        """The joint motion of ``rows`` of a one-body plan (from ``guess``, (N, nj) joints)."""
        pitch = None if pattern.pitch is None else pattern.pitch[rows]
        motion = self.ik.solve_pattern(pattern.t[rows], pattern.com_pos[rows],
                                       pattern.foot_left[rows], pattern.foot_right[rows],
                                       q_guess=guess, yaw=pattern.headings[rows],
                                       pitch=pitch)  # fmt: skip
        return motion.q, motion.base_pos, motion.base_quat

    def first_pattern(self) -> Pattern:
        """The whole schedule's plan from standing, with joints and headings."""
        from ezr.robots.registry import get_robot

        plan = self._footsteps(self.commands.segments, None, None)
        self._steps = plan.steps
        pattern, motion, _ = self._pattern(self.config, plan.rows, None)
        assert isinstance(motion, tuple)
        q, base_pos, base_quat = motion
        if pattern.q is None:
            names = get_robot(self.config.robot.name).joint_names
            pattern = pattern.with_joints(q, names, base_pos, base_quat)
        if pattern.yaw is None:
            pattern.yaw = np.zeros((len(pattern), 3))
        if self.config.planner.iamr_mode == "multibody":
            self._iamr = np.array(pattern.iamr[:, :2])
        return pattern

    # ------------------------------------------------------------------ online
    def attach(self, stabilizer: DcmStabilizer) -> None:
        """Replan through this stabilizer (started on the first pattern's reference)."""
        self._stabilizer = stabilizer
        support = np.asarray(stabilizer.ref.support)
        ends = np.flatnonzero((support[:-1] != SUPPORT_DOUBLE) & (support[1:] == SUPPORT_DOUBLE))
        self._touchdowns = {int(e) + 1: j + 1 for j, e in enumerate(ends[:-1])}
        if self._iamr is not None:  # the reference's ticks, standing (no L̇) past the plan
            iamr = np.zeros((support.shape[0], 2))
            m = min(iamr.shape[0], self._iamr.shape[0])
            iamr[:m] = self._iamr[:m]
            self._iamr = iamr

    def __call__(self, k: int) -> None:
        """Before tick ``k``: replan at a touch-down, write the joint motion ahead.

        At a touch-down the rest is replanned from the stabilizer's estimate; at every
        tick the last one-body replan's joint motion is written
        :data:`~ezr.control.reference_rows.AHEAD_TICKS` ticks ahead
        (:class:`~ezr.control.reference_rows.MotionRows`). A sample of that motion the
        legs cannot reach is recorded as a failure; from it on the reference keeps the
        joint motion it had (the plan before, at those ticks).
        """
        self._follow_holds()
        landed = self._touchdowns.get(k)
        if landed is not None and self._stabilizer is not None:
            wall = time.perf_counter()
            try:
                self._replan(k, landed)
            except EzrError as exc:  # the walk goes on with the last plan, as a robot's would
                self.failures.append((k, str(exc)))
                self._take_stale(k)
            self.costs_s.append(time.perf_counter() - wall)
        rows = self._rows
        if rows is not None and self._stabilizer is not None:
            try:
                if not rows.write(self._stabilizer.ref, k + AHEAD_TICKS):
                    self._rows = None
            except EzrError as exc:
                self.failures.append((k, f"the joint motion of tick {rows.tick}'s plan: {exc}"))
                self._rows = None

    def _follow_holds(self) -> None:
        """Move the ticks this replanner holds past the stabilizer's new step timing holds.

        A hold (:mod:`ezr.control.step_timing`) shifts the reference's rows from its first
        tick on by its length: so do the touch-downs to come, the last plan's rows not yet
        written and the rows the stabilizer has not taken.
        """
        stab = self._stabilizer
        if stab is None or len(stab.holds) <= self._holds:
            return
        for k0, ticks in stab.holds[self._holds :]:
            rows = self._rows
            if rows is not None and rows.tick + rows.series.done >= k0:  # not yet written
                rows.tick += ticks
            if self._iamr is not None:  # as the reference's rows (step_timing.hold_reference)
                held = self._iamr
                held[k0 + ticks :] = held[k0 : held.shape[0] - ticks].copy()
                held[k0 : k0 + ticks] = held[k0]
            self._touchdowns = {t + ticks if t >= k0 else t: j for t, j in self._touchdowns.items()}
            if self._pending is not None and self._pending[1] + self._pending[2] >= k0:
                pattern, start, solved, window, final = self._pending
                self._pending = (pattern, start + ticks, solved, window, final)
            if self._stale is not None:
                first, last = self._stale
                self._stale = (first + ticks if first >= k0 else first, last + ticks)
        self._holds = len(stab.holds)

    def _take_stale(self, k: int) -> None:
        """The stabilizer takes the last plan's rows from tick ``k`` on, if it has not yet.

        A replan writes only the rows the stabilizer takes at once into the reference; the
        rest of its plan is written, with its joint motion solved, here. If that motion
        cannot be solved the reference keeps the plan before (recorded as a failure).
        """
        if self._stale is None or self._stabilizer is None:
            return
        stale, self._stale = self._stale, None
        ref = self._stabilizer.ref
        if self._pending is not None:
            whole, k0, solved, window, final = self._pending
            self._pending = None
            try:
                pattern = whole()
                rows = slice(solved, min(window, len(pattern)))
                motion = self._motion(pattern, rows, ref.q[k0 + rows.start : k0 + rows.stop])
            except EzrError as exc:
                self.failures.append((k, f"the rest of the plan of tick {k0}: {exc}"))
                return
            splice(ref, pattern, k0, rows, final)
            write_motion(ref, motion, k0 + rows.start, rows.stop - rows.start,
                               final and rows.stop >= len(pattern))  # fmt: skip
        self._stabilizer.replan(max(k, stale[0]), stale[1])

    def _replan(self, k0: int, landed: int) -> None:
        stab = self._stabilizer
        assert stab is not None
        ref, est = stab.ref, stab.estimator.estimate
        gait, h = self.config.gait, self.commands.horizon_steps
        period = gait.single_support_s + gait.double_support_s
        left_steps = self._steps - landed  # landings still to come, closing one included
        horizon = min(h, left_steps - 1)
        # A hair short of whole periods: the step count is the periods' ceiling.
        segments = self.commands.after(landed * period, horizon * period * (1.0 - 1e-9))
        if not segments:  # the last steps are planned: walk them
            self._take_stale(k0)
            return
        carrier = 0 if int(ref.support[k0 - 1]) == 1 else 1  # the last single support's
        placed = (stab.plan_left[k0 - 1], stab.plan_right[k0 - 1])  # where it put them
        stance = self._stance(ref, k0, np.asarray(est.sole), est.sole_yaw)
        # The last single support's foot swings next; the one that has just landed carries.
        plan = self._footsteps(segments, stance, "right" if carrier == 0 else "left")
        # The CoM state of the plan as the footstep adjustment shifted it, moved as the foot
        # that carried the robot is estimated to lie from where the controller put it:
        # the IK's targets stay continuous.
        start = np.zeros((3, 2))
        shifted = stab.plan_com[k0 - 1, :2]
        start[0] = shifted + np.asarray(est.sole[carrier, :2]) - placed[carrier][:2]
        start[1] = stab.omega * (stab.plan_dcm[k0 - 1] - shifted)
        start[2] = (ref.com_vel[k0, :2] - ref.com_vel[k0 - 1, :2]) / stab.dt
        ds = float(np.argmax(np.asarray(ref.support[k0:]) != SUPPORT_DOUBLE)) * stab.dt
        final = horizon + 1 >= left_steps
        config = self.config.replace(gait={"start_s": round(ds, 9)})
        window = plan_window(ref, k0, horizon + 1, final)
        end = ref.t.shape[0] if final else k0 + window
        # The stabilizer's tables up to the next replan (two ticks of margin); the rest of
        # the new rows, and their joint motion, only if that replan fails (:meth:`__call__`).
        later = [t for t in self._touchdowns if k0 < t < end]
        upto = min(later) + 2 if later else end
        # The rows the stabilizer takes now, two ticks more (it differences them), are
        # written with their joint motion; the rest when it takes them.
        solved = min(upto + 2, end) - k0
        pattern, motion, whole = self._pattern(config, plan.rows, start,
                                               None if final else solved, k0,
                                               None if final else solved)  # fmt: skip
        if isinstance(motion, tuple):
            m = min(window, len(pattern), motion[0].shape[0])
            splice(ref, pattern, k0, slice(0, m), final)
            write_motion(ref, motion, k0, m, final and m >= len(pattern))
            self._rows = None
        else:  # the first ticks' joint motion now (before any row is written), the rest later
            m = min(window, len(pattern), motion.n)
            first = motion.solve(AHEAD_TICKS + 1)
            splice(ref, pattern, k0, slice(0, m), final)
            write_motion(ref, (first.q, first.base_pos, first.base_quat), k0, first.t.shape[0],
                         False)  # fmt: skip
            self._rows = MotionRows(motion, k0) if motion.done < motion.n else None
        if self._iamr is not None:
            self._iamr[k0 : k0 + m] = pattern.iamr[:m, :2]
        self._pending = None if m >= min(window, len(pattern)) else (
            whole, k0, m, window, final)  # fmt: skip
        stab.replan(k0, upto)
        self._stale = (upto, end) if upto < end else None

    @staticmethod
    def _stance(ref: Reference, k0: int, sole: _FloatArray, yaw: _FloatArray) -> tuple[Any, Any]:
        from ezr.planning.footstep_list import Footstep

        planned = np.zeros(3) if ref.yaw is None else ref.yaw[k0]

        def foot(i: int) -> Footstep:
            name: Foot = "left" if i == 0 else "right"
            heading = math.degrees(near(float(yaw[i]), float(planned[1 + i])))
            return Footstep(name, float(sole[i, 0]), float(sole[i, 1]), heading)

        return foot(0), foot(1)
