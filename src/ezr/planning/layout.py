"""Where and when the walk's phases are: footsteps, timing and ZMP references.

A :class:`Layout` is what the planner (:mod:`ezr.planning.planner`) needs before it
integrates anything: one :class:`~ezr.planning.footsteps.StepDesign` per single support
(support sole pose, swing sole's lift-off and touch-down poses, ZMP reference and the
boundary CoM positions, all in the support sole's frame, turned by its yaw), the
:class:`Timeline` of the phases, the ZMP references at the ends of every double support,
and the two standing states the walk starts and ends at.

Two layouts exist. :func:`straight_layout` is the gait designer's straight walk
(:func:`ezr.planning.footsteps.design_steps`: closed-form LIPM boundaries). :func:`footstep_layout`
walks a footstep plan (:mod:`ezr.planning.footstep_plan`) with any sole poses, yaws and
per-step timing: its boundary CoM positions come from the linear inverted pendulum
solved over the whole walk at once for a ZMP reference that is constant in each single
support and moves smoothly between the feet in double support
(:func:`ezr.planning.lipm_boundaries.lipm_boundaries`), which needs no assumption about the
footsteps' geometry.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ezr.errors import ConfigError
from ezr.params import Config
from ezr.planning.footstep_list import Footstep
from ezr.planning.footsteps import StepDesign, design_steps, hip_to_sole
from ezr.planning.frames import rotation
from ezr.planning.lipm_boundaries import lipm_boundaries, lipm_coms

__all__ = ["Layout", "Timeline", "check_reach", "footstep_layout", "straight_layout"]

_FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class Timeline:
    """The phases' durations, every one a whole number of control periods.

    Attributes:
        dt: control period [s].
        start_s: the starting double support, from standing [s].
        single_s: each single support, in order [s].
        double_s: each double support between two single supports (one fewer) [s].
        stop_s: the stopping double support, to standing [s].
    """

    dt: float
    start_s: float
    single_s: tuple[float, ...]
    double_s: tuple[float, ...]
    stop_s: float

    @classmethod
    def of_gait(cls, config: Config) -> Timeline:
        """The straight walk's timeline: every step the gait's durations."""
        g = config.gait
        return cls(config.planner.dt_s, g.start_s, (g.single_support_s,) * g.steps,
                   (g.double_support_s,) * (g.steps - 1), g.stop_s)  # fmt: skip

    def _n(self, duration: float) -> int:
        return round(duration / self.dt)

    @property
    def steps(self) -> int:
        """Number of single supports."""
        return len(self.single_s)

    def single_samples(self) -> list[int]:
        """Samples of each single support."""
        return [self._n(d) for d in self.single_s]

    def double_samples(self) -> list[int]:
        """Samples of each double support: the start's, those between steps, the stop's."""
        return [self._n(d) for d in (self.start_s, *self.double_s, self.stop_s)]

    def starts(self) -> list[int]:
        """First sample of each single support."""
        out, i = [], self._n(self.start_s)
        for k, m in enumerate(self.single_samples()):
            out.append(i)
            i += m + (self._n(self.double_s[k]) if k < len(self.double_s) else 0)
        return out

    def samples(self) -> int:
        """Samples of the whole walk, both ends included."""
        durations = [self.start_s, self.stop_s, *self.single_s, *self.double_s]
        return sum(self._n(d) for d in durations) + 1


@dataclass(frozen=True)
class Layout:
    """Everything the planner needs to know about a walk before integrating it.

    Attributes:
        designs: one per single support, in order.
        timeline: the phases' durations.
        refs: ZMP references at the double supports' ends, world frame [m]: standing
            start, each single support's, standing end ((2,) each).
        feet_start: (2, 3) the left and right sole centers the walk starts on [m].
        yaw_start: (2,) their headings (left, right) [rad].
        standing_start: (3, 2) CoM (x, y) position, velocity, acceleration at the start.
        standing_end: (3, 2) the same at the end (at rest).
        turned: whether any sole is turned (the pattern then carries its headings).
        com_start: (2,) the CoM at the start of a walk that starts moving (a replanned
            one); None for a walk from standing.
        fit_double_supports: whether every IAMR mode's double supports fit their ZMP to
            the smooth path between the references
            (:func:`ezr.planning.double_support.fit_double_support`), as the
            ``multibody`` mode's always do: the boundaries of the whole walk's LIPM are
            made for that path, not for a ZMP that jumps between the feet.
    """

    designs: list[StepDesign]
    timeline: Timeline
    refs: list[_FloatArray]
    feet_start: _FloatArray
    yaw_start: _FloatArray
    standing_start: _FloatArray
    standing_end: _FloatArray
    turned: bool
    com_start: _FloatArray | None = None
    fit_double_supports: bool = False


def straight_layout(config: Config) -> Layout:
    """The gait designer's straight walk (:func:`ezr.planning.footsteps.design_steps`)."""
    designs = design_steps(config)
    standing_end = np.zeros((3, 2))
    standing_end[0] = [designs[-1].sole_world[0], 0.0]
    refs = [np.zeros(2), *[d.zmp_support + d.sole_world[:2] for d in designs]]
    refs.append(standing_end[0].copy())
    half = config.gait.step_width_m / 2
    feet = np.array([[0.0, half, 0.0], [0.0, -half, 0.0]])
    return Layout(designs, Timeline.of_gait(config), refs, feet, np.zeros(2),
                  np.zeros((3, 2)), standing_end, turned=False)  # fmt: skip


def footstep_layout(
    config: Config, rows: Sequence[Footstep], start: _FloatArray | None = None
) -> Layout:
    """The layout of a footstep plan: rows 0-1 the standing soles, then the landings.

    Each landing is one single support on the other foot, with the timing of its row
    (the gait's where none is given; the last row's double support is the stop). The
    ZMP reference of a single support is ``(zmp_x_m, zmp_y_m inward)`` in its sole's
    frame. The boundary CoM positions come from the whole walk's LIPM
    (:func:`ezr.planning.lipm_boundaries.lipm_boundaries` with no IAMR input).

    Args:
        config: the parameters (gait timing, ZMP offsets, robot).
        rows: the plan's rows (:class:`ezr.planning.footstep_list.Footstep`).
        start: (3, 2) CoM (x, y) position, velocity and acceleration the walk starts
            from, world [m, m/s, m/s²] (a replanned walk: the first double support joins
            it); None: standing at rest over the midpoint of the first two soles.

    Raises:
        ConfigError: the legs cannot reach a boundary of a single support.
    """
    g = config.gait
    pose: dict[str, tuple[_FloatArray, float]] = {
        r.foot: (np.array([r.x_m, r.y_m, 0.0]), r.yaw_rad) for r in rows[:2]
    }
    feet_start = np.array([pose["left"][0], pose["right"][0]])
    yaw_start = np.array([pose["left"][1], pose["right"][1]])
    landings = rows[2:]
    designs, single, double = [], [], []
    for k, row in enumerate(landings):
        swing = row.foot
        support = "right" if swing == "left" else "left"
        sole, yaw = pose[support]
        side = 1.0 if support == "left" else -1.0
        zmp = np.array([g.zmp_x_m, -side * g.zmp_y_m])
        ss = g.single_support_s if row.single_support_s is None else row.single_support_s
        last = k == len(landings) - 1
        ds = row.double_support_s
        ds = (g.stop_s if last else g.double_support_s) if ds is None else ds
        single.append(ss)
        double.append(ds)
        target = (np.array([row.x_m, row.y_m, 0.0]), row.yaw_rad)
        designs.append(StepDesign(
            index=k, support=support, sole_world=sole.copy(),
            swing_from_world=pose[swing][0].copy(), swing_to_world=target[0],
            zmp_support=zmp, com_start_support=np.zeros(2), com_end_support=np.zeros(2),
            lipm_velocity_start=np.zeros(2), yaw=yaw, swing_from_yaw=pose[swing][1],
            swing_to_yaw=target[1], single_support_s=ss,
        ))  # fmt: skip
        pose[swing] = target
    timeline = Timeline(config.planner.dt_s, g.start_s, tuple(single), tuple(double[:-1]),
                        double[-1])  # fmt: skip
    refs = [feet_start[:, :2].mean(axis=0)]
    refs += [d.sole_world[:2] + rotation(d.yaw) @ d.zmp_support for d in designs]
    end = 0.5 * (pose["left"][0][:2] + pose["right"][0][:2])
    refs.append(end)
    standing_start, standing_end = np.zeros((3, 2)), np.zeros((3, 2))
    standing_start[0], standing_end[0] = refs[0], end
    com_start = None
    if start is not None:
        standing_start = np.array(start, dtype=float).reshape(3, 2)
        com_start = standing_start[0].copy()
        refs[0] = _moving_start_zmp(config, timeline, refs, standing_start)
    designs = lipm_boundaries(config, designs, timeline.starts(), timeline.single_samples(),
                              refs, np.zeros((timeline.samples(), 2)), com_start)  # fmt: skip
    turned = bool(np.any(yaw_start != 0.0) or any(r.yaw_rad != 0.0 for r in landings))
    layout = Layout(designs, timeline, refs, feet_start, yaw_start, standing_start,
                    standing_end, turned, com_start, fit_double_supports=True)  # fmt: skip
    check_reach(config, layout)
    return layout


def _moving_start_zmp(
    config: Config, timeline: Timeline, refs: list[_FloatArray], start: _FloatArray
) -> _FloatArray:
    """(2,) the first ZMP reference that makes the whole walk's LIPM leave at ``start``.

    The LIPM is solved between two positions, the start's and the standing end's; its
    velocity at the start then follows from the ZMP path. The path in the first double
    support runs from ``refs[0]`` to the first single support's reference, and the
    solution is affine in ``refs[0]``: this is the ``refs[0]`` whose solution starts at
    ``start``'s velocity (two solves give the affine map, per axis).
    """
    starts, m_ss = timeline.starts(), timeline.single_samples()
    shift = np.zeros((timeline.samples(), 2))
    dt = config.planner.dt_s
    guess = start[0] - config.robot.com_height_m / config.planner.gravity_mps2 * start[2]

    # Both solutions in one solve; the velocity at the start of each.
    coms = lipm_coms(config, starts, m_ss, [[first, *refs[1:]] for first in (guess, guess + 1.0)],
                     shift, start[0])  # fmt: skip
    base, moved = ((com[1] - com[0]) / dt for com in coms)
    gain = moved - base  # per axis: the path's weight is the same on both
    result: _FloatArray = guess + (start[1] - base) / gain
    return result


def check_reach(config: Config, layout: Layout) -> None:
    """Both legs reach their soles at every single support's boundaries.

    The hips are taken at the CoM's horizontal position, ``com_above_hip_m`` below it
    and ``hip_width_m/2`` to each side across the pelvis heading (the mean of the two
    soles' headings); a leg may stretch to 98 % of ``leg_length_m``.

    Raises:
        ConfigError: a leg is out of reach, naming the step and the distances.
    """
    robot = config.robot
    limit = 0.98 * robot.leg_length_m
    half = robot.hip_width_m / 2
    for d in layout.designs:
        c, s = math.cos(d.yaw), math.sin(d.yaw)
        boundaries = []
        for (x, y), other, other_yaw in (
            (d.com_start_support, d.swing_from_world, d.swing_from_yaw),
            (d.com_end_support, d.swing_to_world, d.swing_to_yaw),
        ):  # fmt: skip
            turn = other_yaw - d.yaw
            heading = d.yaw + 0.5 * (turn - 2.0 * math.pi * round(turn / (2.0 * math.pi)))
            com = (d.sole_world[0] + c * x - s * y, d.sole_world[1] + s * x + c * y)
            boundaries.append((com, other, (-math.sin(heading) * half, math.cos(heading) * half)))
        reach = max(hip_to_sole(config, d, tuple(boundaries)))
        if reach > limit:
            raise ConfigError(
                f"step {d.index + 1} (on the {d.support} foot) is out of reach: it "
                f"needs {reach:.3f} m from hip to sole but the leg reaches at most "
                f"{limit:.3f} m (98 % of leg_length_m={robot.leg_length_m:.3f} at "
                f"com_height_m={robot.com_height_m:.4f}); "
                "shorten the step or lengthen its single support"
            )
