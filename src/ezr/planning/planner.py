"""The whole walk: a start, single supports joined by double supports, and a stop.

:func:`plan` runs the gait designer (:mod:`ezr.planning.footsteps`), solves every single support
(:mod:`ezr.planning.single_support`), joins consecutive ones with polynomial double supports
(:mod:`ezr.planning.double_support`) and samples everything, swing feet included
(:mod:`ezr.planning.swing`), into one :class:`~ezr.pattern.Pattern`.

Timeline: a starting double support of ``start_s`` from standing at rest (CoM over the
midpoint of the sole centers), then ``steps`` single supports of ``single_support_s``
separated by double supports of ``double_support_s``, then a stopping double support of
``stop_s`` that ends at rest with the feet side by side. Every join is C²: each double
support matches position, velocity and acceleration of the states on either side.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ezr._version import __version__
from ezr.errors import ConfigError
from ezr.params import Config
from ezr.pattern import SUPPORT_DOUBLE, SUPPORT_LEFT, SUPPORT_RIGHT, Pattern
from ezr.planning.double_support import DoubleSupport, fit_double_support, plan_double_support
from ezr.planning.foot_roll import SoleRoll
from ezr.planning.footsteps import StepDesign
from ezr.planning.frames import to_support, to_world, wrap_angle
from ezr.planning.layout import Layout, Timeline, footstep_layout, straight_layout
from ezr.planning.lipm_boundaries import lipm_boundaries, zmp_ends, zmp_travels
from ezr.planning.single_support import SingleSupport, single_meta, solve_single_support
from ezr.planning.swing import smoothstep, swing_trajectory

__all__ = ["plan", "sample_count", "walk_layout"]

#: Where the ZMP arrives at each reference and where it leaves it (:func:`zmp_ends`).
_Ends = tuple[list[NDArray[np.float64]], list[NDArray[np.float64]]]


def _world_state(design: StepDesign, ss: SingleSupport, index: int) -> NDArray[np.float64]:
    """(3, 2) world position, velocity, acceleration of the CoM's (x, y) at a sample."""
    out = to_world(design.yaw, ss.com_support[index, :, :2])
    out[0] += design.sole_world[:2]
    return out


def walk_layout(config: Config) -> Layout:
    """The walk's layout: the straight designer's, or its footstep plan's (``[footsteps]``)."""
    if config.footsteps.walk == "straight":
        return straight_layout(config)
    from ezr.planning.footstep_plan import footstep_plan

    return footstep_layout(config, footstep_plan(config).rows)


def _point_mass_zmp(state: NDArray[np.float64], z: float, g: float) -> NDArray[np.float64]:
    return state[0] - z / g * state[2]


def sample_count(config: Config) -> int:
    """Number of samples of the planned walk, both ends included."""
    if config.footsteps.walk == "straight":
        return Timeline.of_gait(config).samples()
    return walk_layout(config).timeline.samples()


def plan(
    config: Config | None = None,
    iamr_input: ArrayLike | None = None,
    layout: Layout | None = None,
    upto: int | None = None,
) -> Pattern:
    """Plan a walk from standing to standing: straight, or on a footstep plan.

    One pass of the planner. The ``multibody`` IAMR mode needs the robot's L̇ as
    ``iamr_input``: its whole iteration, with the robot model, is
    :func:`ezr.consistency.plan_multibody` (and :func:`ezr.plan` calls it).

    Args:
        config: robot, gait and planner parameters (default: the paper's setting).
        iamr_input: (N, 2) IAMR input (L̇x, L̇y) about the CoM at every sample of the walk
            (:func:`sample_count`), world axes [N·m], added to the mode's own IAMR in single
            support. In double support, where the CoM polynomial is fixed, it shifts the
            reported ``zmp_ref`` to the ZMP that CoM motion has with this IAMR.
        layout: the walk's footsteps and timing (default: :func:`walk_layout` of the
            config), e.g. a replanned walk's that starts from a moving state.
        upto: sample only the phases that begin before this sample (every boundary is
            solved all the same): the samples before it are the whole plan's, to the bit,
            the later ones are left as they start (an online replan that keeps only its
            first rows, :mod:`ezr.control.replan`).

    Returns:
        The sampled pattern, without joint angles (see :mod:`ezr.robots.ik`).

    Raises:
        ConfigError: a parameter makes the walk impossible (e.g. out of reach).
        ConvergenceError: a single-support boundary-value problem has no solution.
    """
    config = Config() if config is None else config
    layout = walk_layout(config) if layout is None else layout
    timeline = layout.timeline
    u = _iamr_input(config, iamr_input, timeline.samples())
    designs = layout.designs
    starts, m_ss = timeline.starts(), timeline.single_samples()
    weight = config.robot.mass_kg * config.planner.gravity_mps2
    if config.planner.iamr_mode == "multibody":
        designs = lipm_boundaries(config, designs, starts, m_ss, layout.refs, u / weight,
                                  layout.com_start)  # fmt: skip
    singles = _solve_singles(config, designs, starts, m_ss, u)
    if layout.fit_double_supports and config.planner.iamr_mode in _OWN_IAMR:
        # The whole walk's LIPM again, with the mode's own IAMR as the ZMP shift (as the
        # multibody mode's L̇): boundaries the mode's single supports reach smoothly.
        own = np.zeros_like(u)
        for d, ss, i0, m in zip(designs, singles, starts, m_ss, strict=True):
            own[i0 : i0 + m + 1] = to_world(d.yaw, ss.iamr[:, :2])
        designs = lipm_boundaries(config, designs, starts, m_ss, layout.refs, own / weight,
                                  layout.com_start)  # fmt: skip
        singles = _solve_singles(config, designs, starts, m_ss, u, _needed(starts, m_ss, upto))
    fit = config.planner.iamr_mode == "multibody" or layout.fit_double_supports
    ends = zmp_ends(layout.refs, zmp_travels(config, designs))
    joins = _Joins(config, ends, u, weight, fit)
    phases = _phase_list(layout)
    samples = _Samples(config, layout, ends)

    def state(at: Any) -> NDArray[np.float64]:  # a standing state, or (phase, sample)'s
        if isinstance(at, np.ndarray):
            return at
        return _world_state(designs[at[0]], singles[at[0]], at[1])

    i0 = 0
    for idx, (kind, item) in enumerate(phases):
        if upto is not None and i0 >= upto:
            break
        if kind == "double":
            start, end, duration, first, k = item
            ds = joins(state(start), state(end), duration, first, k)
            i0 += samples.double(i0, ds, final=idx == len(phases) - 1, u=u)
        else:
            assert i0 == starts[item]
            i0 += samples.single(i0, designs[item], singles[item], m_ss[item])
    return samples.pattern(config)


#: One-body IAMR modes with an IAMR of their own (``zero`` has none: its single supports
#: are the LIPM's, whose boundaries the whole walk's LIPM already is).
_OWN_IAMR = ("euler", "euler_inertia_rate")


def _solve_singles(
    config: Config,
    designs: list[StepDesign],
    starts: list[int],
    m_ss: list[int],
    u: NDArray[np.float64],
    needed: int | None = None,
) -> list[SingleSupport]:
    """Every single support's boundary-value problem, in its sole's turned frame.

    Each starts from the LIPM's initial velocity corrected as the same side's step before
    needed (in a steady walk the two are alike): fewer integrations to the same solution.
    Only the first ``needed`` (all when None): a plan sampled part of the way.
    """
    singles: list[SingleSupport] = []
    travel = np.array([config.gait.zmp_travel_m, 0.0])  # along the support sole
    for k, (d, i0, m) in enumerate(zip(designs, starts, m_ss, strict=True)):
        if needed is not None and k >= needed:
            break
        before = singles[k - 2] if k >= 2 and designs[k - 2].support == d.support else None
        singles.append(solve_single_support(
            config, d.com_start_support, d.com_end_support, d.zmp_support,
            d.lipm_velocity_start, to_support(d.yaw, u[i0 : i0 + m + 1]),
            duration_s=d.single_support_s,
            correction=None if before is None else before.correction,
            zmp_travel=travel,
        ))  # fmt: skip
    return singles


def _iamr_input(config: Config, iamr_input: ArrayLike | None, n: int) -> NDArray[np.float64]:
    """(N, 2) the IAMR input, zeros when omitted; checked against the mode and the walk.

    Raises:
        ConfigError: the ``multibody`` mode without an IAMR input.
        ValueError: the input is not finite of shape (N, 2).
    """
    if config.planner.iamr_mode == "multibody" and iamr_input is None:
        raise ConfigError(
            "iamr_mode='multibody' needs the robot's centroidal L̇ as iamr_input: plan it with "
            "ezr.plan or ezr.consistency.plan_multibody, which iterate with the robot model"
        )
    u = np.zeros((n, 2)) if iamr_input is None else np.asarray(iamr_input, dtype=float)
    if u.shape != (n, 2) or not np.all(np.isfinite(u)):
        raise ValueError(f"iamr_input must be finite of shape ({n}, 2): got {u.shape}")
    return u


class _Joins:
    """The double supports that join the walk's states (the IAMR mode's kind)."""

    def __init__(
        self, config: Config, ends: _Ends, u: NDArray[np.float64], weight: float, fit: bool
    ) -> None:
        self.config, self.u, self.weight, self.fit = config, u, weight, fit
        self.arrive, self.leave = ends

    def __call__(
        self, start: NDArray[np.float64], end: NDArray[np.float64], T: float, i0: int, k: int
    ) -> DoubleSupport:
        """The double support of ``T`` from ``start`` to ``end`` (CoM states).

        It begins at sample ``i0``, between the ZMP references ``k`` and ``k + 1``: from
        where the ZMP leaves the one to where it arrives at the other.
        """
        gait, planner = self.config.gait, self.config.planner
        z, g, dt = self.config.robot.com_height_m, planner.gravity_mps2, planner.dt_s
        if self.fit:
            # Fit the ZMP, with the robot's L̇, to a smooth path between the references.
            m = round(T / dt)
            tau = np.arange(m + 1) * dt
            blend = smoothstep(np.arange(m + 1, dtype=float) / m)[0][:, None]
            path = (1.0 - blend) * self.leave[k] + blend * self.arrive[k + 1]
            ldot = self.u[i0 : i0 + m + 1]
            target = path + np.column_stack([ldot[:, 1], -ldot[:, 0]]) / self.weight
            return fit_double_support(
                start, end, T, com_height=z, gravity=g, tau=tau, zmp_target=target
            )
        mid = None
        if gait.double_support_order == 6:
            mid = 0.5 * (_point_mass_zmp(start, z, g) + _point_mass_zmp(end, z, g))
        return plan_double_support(start, end, T, com_height=z, gravity=g, mid_zmp=mid)


def _needed(starts: list[int], m_ss: list[int], upto: int | None) -> int | None:
    """The single supports needed up to ``upto``: those a double support begun before joins."""
    if upto is None:
        return None
    return 1 + sum(1 for i, m in zip(starts[:-1], m_ss[:-1], strict=True) if i + m < upto)


def _phase_list(layout: Layout) -> list[tuple[str, Any]]:
    """The walk's phases in order: ("double", its join's arguments) or ("single", index).

    A double support's ends are standing states or ``(single support, sample)``, made
    into states and joined (:class:`_Joins`) when it is sampled.
    """
    timeline = layout.timeline
    starts, m_ss = timeline.starts(), timeline.single_samples()
    count = len(layout.designs)
    phases: list[tuple[str, Any]] = [
        ("double", (layout.standing_start, (0, 0), timeline.start_s, 0, 0))
    ]
    for k in range(count):
        phases.append(("single", k))
        if k + 1 < count:
            between = ((k, -1), (k + 1, 0), timeline.double_s[k], starts[k] + m_ss[k], k + 1)
            phases.append(("double", between))
    stop = ((count - 1, -1), layout.standing_end, timeline.stop_s,
            starts[-1] + m_ss[-1], count)  # fmt: skip
    phases.append(("double", stop))
    return phases


class _Samples:
    """The pattern's arrays, filled phase by phase."""

    def __init__(self, config: Config, layout: Layout, ends: _Ends) -> None:
        dt, n = config.planner.dt_s, layout.timeline.samples()
        self.config, self.turned = config, layout.turned
        self.t = np.arange(n, dtype=float) * dt
        self.com_pos = np.zeros((n, 3))
        self.com_pos[:, 2] = config.robot.com_height_m
        self.com_vel = np.zeros((n, 3))
        self.com_acc = np.zeros((n, 3))
        self.zmp_ref = np.zeros((n, 2))
        self.iamr = np.zeros((n, 2))
        self.support = np.zeros(n, dtype=np.int64)
        self.feet = {
            "left": np.tile(layout.feet_start[0], (n, 1)),
            "right": np.tile(layout.feet_start[1], (n, 1)),
        }
        self.current = {side: self.feet[side][0].copy() for side in ("left", "right")}
        # Sole headings, unwrapped along the walk [rad].
        self.yaw = {
            "left": np.full(n, layout.yaw_start[0]),
            "right": np.full(n, layout.yaw_start[1]),
        }
        self.current_yaw = {"left": float(layout.yaw_start[0]), "right": float(layout.yaw_start[1])}
        self.meta_phases: list[dict[str, Any]] = []
        self.roll = SoleRoll(config, n, ends, layout.timeline.double_samples())

    def double(self, i0: int, ds: DoubleSupport, final: bool, u: NDArray[np.float64]) -> int:
        """Sample a double support from ``i0`` (its last sample too if ``final``); its length."""
        robot, dt = self.config.robot, self.config.planner.dt_s
        z, g = robot.com_height_m, self.config.planner.gravity_mps2
        m = round(ds.duration / dt)
        count = m + 1 if final else m
        state = ds.evaluate(np.arange(count) * dt)
        sl = slice(i0, i0 + count)
        self.com_pos[sl, :2], self.com_vel[sl, :2], self.com_acc[sl, :2] = (
            state[:, 0],
            state[:, 1],
            state[:, 2],
        )
        # The ZMP of the polynomial CoM motion with the IAMR input, (13).
        self.zmp_ref[sl] = state[:, 0] - z / g * state[:, 2]
        self.zmp_ref[sl, 0] -= u[sl, 1] / (robot.mass_kg * g)
        self.zmp_ref[sl, 1] += u[sl, 0] / (robot.mass_kg * g)
        self.iamr[sl] = u[sl]
        self.support[sl] = SUPPORT_DOUBLE
        for side in ("left", "right"):
            self.feet[side][sl] = self.current[side]
            self.yaw[side][sl] = self.current_yaw[side]
        self.roll.flatten(self.feet, i0)
        self.meta_phases.append(
            {
                "kind": "double",
                "t_start": i0 * dt,
                "t_end": (i0 + m) * dt,
                "support": None,
                "sole_center": None,
                "order": int(ds.polys[0].degree()),
            }
        )
        return m

    def single(self, i0: int, d: StepDesign, ss: SingleSupport, m: int) -> int:
        """Sample a single support of ``m`` samples from ``i0``, swing foot included."""
        gait, dt = self.config.gait, self.config.planner.dt_s
        duration = gait.single_support_s if d.single_support_s is None else d.single_support_s
        sl = slice(i0, i0 + m)
        self.com_pos[sl, :2] = to_world(d.yaw, ss.com_support[:m, 0, :2]) + d.sole_world[:2]
        self.com_vel[sl, :2] = to_world(d.yaw, ss.com_support[:m, 1, :2])
        self.com_acc[sl, :2] = to_world(d.yaw, ss.com_support[:m, 2, :2])
        self.com_pos[sl, 2], self.com_vel[sl, 2], self.com_acc[sl, 2] = ss.com_support[:m, :, 2].T
        travel = np.outer(np.arange(m) / m - 0.5, ss.zmp_travel_support)  # heel to toe
        self.zmp_ref[sl] = to_world(d.yaw, d.zmp_support + travel) + d.sole_world[:2]
        self.iamr[sl] = to_world(d.yaw, ss.iamr[:m, :2])
        self.support[sl] = SUPPORT_LEFT if d.support == "left" else SUPPORT_RIGHT
        swing_side = "right" if d.support == "left" else "left"
        self.feet[d.support][sl] = d.sole_world
        tau = np.arange(m) * dt
        start, end = self.roll.swing_ends(d)
        swing = swing_trajectory(
            start, end, gait.foot_height_m, duration, tau, rise=gait.swing_rise_s / duration
        )
        self.feet[swing_side][sl] = swing[:, 0]
        self.roll.swing(self.feet, swing_side, d, i0, m)
        # The swing sole turns with the same smoothstep as it travels: zero end rates.
        turn = wrap_angle(d.swing_to_yaw - d.swing_from_yaw)
        start_yaw = self.current_yaw[swing_side]
        self.yaw[d.support][sl] = self.current_yaw[d.support]
        self.yaw[swing_side][sl] = start_yaw + turn * smoothstep(np.asarray(tau / duration))[0]
        self.current[d.support] = d.sole_world.copy()
        self.current[swing_side] = d.swing_to_world.copy()
        self.current_yaw[swing_side] = start_yaw + turn
        self.meta_phases.append(single_meta(i0, m, dt, d, ss))
        return m

    def headings(self) -> NDArray[np.float64] | None:
        """(N, 3) pelvis, left and right sole headings [rad], None on a straight walk.

        The pelvis faces the mean of the two soles' headings.
        """
        if not self.turned:
            return None
        left, right = self.yaw["left"], self.yaw["right"]
        return np.column_stack([left + 0.5 * wrap_angle(right - left), left, right])

    def pattern(self, config: Config) -> Pattern:
        """The sampled pattern, with its meta."""
        robot, planner = config.robot, config.planner
        meta = {
            "version": __version__,
            "iamr_mode": planner.iamr_mode,
            "dt": planner.dt_s,
            "gravity": planner.gravity_mps2,
            "mass": robot.mass_kg,
            "com_height": robot.com_height_m,
            "inertia_init": [list(row) for row in robot.inertia_kgm2],
            "steps": sum(p["kind"] == "single" for p in self.meta_phases),
            "phases": self.meta_phases,
        }
        return Pattern(
            t=self.t,
            com_pos=self.com_pos,
            com_vel=self.com_vel,
            com_acc=self.com_acc,
            zmp_ref=self.zmp_ref,
            foot_left=self.feet["left"],
            foot_right=self.feet["right"],
            support=self.support,
            iamr=self.iamr,
            meta=meta,
            config=config,
            yaw=self.headings(),
            pitch=self.roll.pitches(),
        )
