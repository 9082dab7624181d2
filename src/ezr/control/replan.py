"""Velocity commands, replanned online from the estimated state at every touch-down.

A command schedule (:class:`Commands`: segments of forward, leftward and turning speed,
then a stop) fixes the walk's timing: ``ceil(duration / step period)`` steps of the
gait's single and double supports and a closing step, so the support sequence is known
from the start and the first plan (:meth:`Replanner.first_pattern`) is the whole
schedule's, from standing. At every touch-down (the first tick of a double support
after a step), :class:`Replanner` plans the next ``horizon_steps`` of the schedule again
(:func:`ezr.planning.footstep_velocity.from_schedule` from the soles where the robot
stands, a closing step after them, and the stop), from the stabilizer's **estimate** of
the CoM position and velocity and of the two soles' poses (never the simulator's
state: it sees the stabilizer's estimator only), with the planner of the config's IAMR
mode and the robot's IK, and writes that plan into the reference from the touch-down
on, through the end of its last full step (a plan's stop is only walked at the end of
the schedule); the stabilizer then refreshes its tables (:meth:`DcmStabilizer.replan`).
Every replan's wall time is kept (:attr:`Replanner.costs_s`): it must fit inside a double
support to run on a robot. A replan that fails (a step out of reach, an IK or shooting
failure) leaves the last plan in place, as a robot's controller would, and is recorded
(:attr:`Replanner.failures`).

A ``multibody`` replan starts its iteration (:func:`ezr.consistency.plan_multibody`)
from the robot's L̇ the reference was planned with at the same ticks (the first plan's,
then each replan's over the rows it wrote), and judges its change over the rows the
stabilizer takes at once (to the next touch-down): the rest, a closing step and a stop
that every replan plans anew, are replanned before they are walked (walked as they are
only if that replan fails), so that judging them would only add passes (on MARI-3's
command walk 3 passes a replan instead of 4).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ezr.config_file import read_toml
from ezr.control.reference_rows import Motion, plan_window, splice, write_motion
from ezr.errors import ConfigError, EzrError
from ezr.params import Config
from ezr.pattern import SUPPORT_DOUBLE, Pattern
from ezr.planning.frames import near

if TYPE_CHECKING:
    import mujoco

    from ezr.control.dcm import DcmStabilizer
    from ezr.control.records import Reference
    from ezr.planning.footstep_list import Foot, Footstep, FootstepPlan
    from ezr.robots.ik_protocol import InverseKinematics

__all__ = ["Commands", "Replanner", "read_commands"]

_FloatArray = NDArray[np.float64]
#: One command segment: vx [m/s], vy [m/s], wz [rad/s], duration [s].
Segment = tuple[float, float, float, float]
#: The most steps a replan looks ahead.
MAX_HORIZON_STEPS = 20


@dataclass(frozen=True)
class Commands:
    """A velocity command schedule and the replanning horizon.

    Attributes:
        segments: ``(vx_mps, vy_mps, wz_radps, duration_s)`` in order: forward and
            leftward speed in the walk's heading frame [m/s], turning rate [rad/s], and
            how long [s]; the walk stops after the last.
        horizon_steps: steps each replan plans ahead (a closing step and the stop follow).
    """

    segments: tuple[Segment, ...]
    horizon_steps: int = 3

    def __post_init__(self) -> None:
        h = self.horizon_steps
        if isinstance(h, bool) or not isinstance(h, int) or not 1 <= h <= MAX_HORIZON_STEPS:
            raise ConfigError(
                f"horizon_steps={h!r} is not valid: use an integer in [1, {MAX_HORIZON_STEPS}]"
            )

    def path(self) -> tuple[float, float]:
        """The command's path length [m] and total turn [rad], integrated exactly."""
        length = sum(math.hypot(vx, vy) * duration for vx, vy, _, duration in self.segments)
        turn = sum(wz * duration for _, _, wz, duration in self.segments)
        return float(length), float(turn)

    @property
    def duration_s(self) -> float:
        """The schedule's length [s]."""
        return float(sum(s[3] for s in self.segments))

    def after(self, t0: float, span: float = math.inf) -> tuple[Segment, ...]:
        """The segments of the window ``[t0, t0 + span)`` of the schedule [s]."""
        out, start = [], 0.0
        for vx, vy, wz, duration in self.segments:
            lo, hi = max(t0, start), min(t0 + span, start + duration)
            if hi - lo > 1e-9:
                out.append((vx, vy, wz, hi - lo))
            start += duration
        return tuple(out)


def read_commands(path: str | Path) -> Commands:
    """A command schedule from TOML: ``horizon_steps`` and ``[[segment]]`` tables.

    Each ``[[segment]]`` has ``vx_mps``, ``vy_mps``, ``wz_radps`` (each 0 when omitted)
    and ``duration_s``.

    Raises:
        ConfigError: the file is not valid TOML, a key is unknown or a value invalid.
    """
    data = read_toml(path, "commands file")
    unknown = sorted(set(data) - {"segment", "horizon_steps"})
    if unknown:
        raise ConfigError(f"commands file: unknown key {unknown[0]!r}: valid are horizon_steps, "
                          "[[segment]]")  # fmt: skip
    tables = data.get("segment")
    if not isinstance(tables, list) or not tables:
        raise ConfigError("commands file: give at least one [[segment]] table")
    keys = ("vx_mps", "vy_mps", "wz_radps", "duration_s")
    segments = []
    for i, table in enumerate(tables):
        if not isinstance(table, dict):
            raise ConfigError(f"commands file: segment {i + 1} must be a table")
        bad = sorted(set(table) - set(keys))
        if bad:
            raise ConfigError(f"commands file: segment {i + 1} has unknown key {bad[0]!r}: "
                              f"valid are {', '.join(keys)}")  # fmt: skip
        if "duration_s" not in table:
            raise ConfigError(f"commands file: segment {i + 1} needs duration_s")
        segments.append(tuple(table.get(k, 0.0) for k in keys))
    from ezr.planning.footstep_velocity import _checked

    return Commands(tuple(_checked(segments)), data.get("horizon_steps", 3))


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
    # The last plan's rows not yet written: the plan, its first tick, the rows written,
    # the rows it replaces and whether it is the last.
    _pending: tuple[Pattern, int, int, int, bool] | None = None
    _stabilizer: DcmStabilizer | None = None
    _holds: int = 0  # the stabilizer's step timing holds followed so far
    _steps: int = 0
    # ``multibody``: the robot's L̇ (x, y) the reference was planned with, at every tick.
    _iamr: _FloatArray | None = None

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
    ) -> tuple[Pattern, Motion]:  # fmt: skip
        """The plan of ``rows`` from ``start`` at tick ``k0``, and its joint motion.

        The joint motion of its first ``solved`` samples (all when None; a ``multibody``
        plan has all of its joint motion). A ``multibody`` replan (``kept``: the samples
        written into the reference, None for all) starts its iteration from the L̇ the
        reference was planned with, and judges its change over the ``kept`` samples:
        the rest (the closing step's stop, which every replan plans anew) is replanned
        before it is walked.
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
            return pattern, (pattern.q, pattern.base_pos, np.asarray(pattern.base_quat))
        pattern = plan(config, layout=layout)
        return pattern, self._motion(pattern, slice(0, solved))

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
        pattern, (q, base_pos, base_quat) = self._pattern(self.config, plan.rows, None)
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
        """At a touch-down tick, replan the rest from the stabilizer's estimate."""
        self._follow_holds()
        landed = self._touchdowns.get(k)
        if landed is None or self._stabilizer is None:
            return
        wall = time.perf_counter()
        try:
            self._replan(k, landed)
        except EzrError as exc:  # the walk goes on with the last plan, as a robot's would
            self.failures.append((k, str(exc)))
            self._take_stale(k)
        self.costs_s.append(time.perf_counter() - wall)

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
            pattern, k0, solved, window, final = self._pending
            self._pending = None
            rows = slice(solved, min(window, len(pattern)))
            try:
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
        pattern, motion = self._pattern(config, plan.rows, start, None if final else solved,
                                        k0, None if final else solved)  # fmt: skip
        m = min(window, len(pattern), motion[0].shape[0])
        if self._iamr is not None:
            self._iamr[k0 : k0 + m] = pattern.iamr[:m, :2]
        splice(ref, pattern, k0, slice(0, m), final)
        write_motion(ref, motion, k0, m, final and m >= len(pattern))
        self._pending = None if m >= min(window, len(pattern)) else (
            pattern, k0, m, window, final)  # fmt: skip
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
