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
from ezr.planning.footsteps import StepDesign, design_steps
from ezr.planning.lipm_boundaries import lipm_boundaries
from ezr.planning.single_support import SingleSupport, solve_single_support
from ezr.planning.swing import smoothstep, swing_trajectory

__all__ = ["plan", "sample_count"]


def _world_state(design: StepDesign, ss: SingleSupport, index: int) -> NDArray[np.float64]:
    """(3, 2) world position, velocity, acceleration of the CoM's (x, y) at a sample."""
    out = ss.com_support[index, :, :2].copy()
    out[0] += design.sole_world[:2]
    return out


def _point_mass_zmp(state: NDArray[np.float64], z: float, g: float) -> NDArray[np.float64]:
    return state[0] - z / g * state[2]


def sample_count(config: Config) -> int:
    """Number of samples of the planned walk, both ends included."""
    g, dt = config.gait, config.planner.dt_s
    durations = [g.start_s, g.stop_s, *[g.single_support_s] * g.steps]
    durations += [g.double_support_s] * (g.steps - 1)
    return sum(round(d / dt) for d in durations) + 1


def plan(config: Config | None = None, iamr_input: ArrayLike | None = None) -> Pattern:
    """Plan a straight walk from standing to standing.

    One pass of the planner. The ``multibody`` IAMR mode needs the robot's L̇ as
    ``iamr_input``: its whole iteration, with the robot model, is
    :func:`ezr.consistency.plan_multibody` (and :func:`ezr.plan` calls it).

    Args:
        config: robot, gait and planner parameters (default: the paper's setting).
        iamr_input: (N, 2) IAMR input (L̇x, L̇y) about the CoM at every sample of the walk
            (:func:`sample_count`), world axes [N·m], added to the mode's own IAMR in single
            support. In double support, where the CoM polynomial is fixed, it shifts the
            reported ``zmp_ref`` to the ZMP that CoM motion has with this IAMR.

    Returns:
        The sampled pattern, without joint angles (see :mod:`ezr.robots.ik`).

    Raises:
        ConfigError: a parameter makes the walk impossible (e.g. out of reach).
        ConvergenceError: a single-support boundary-value problem has no solution.
    """
    config = Config() if config is None else config
    u = _iamr_input(config, iamr_input)
    designs = design_steps(config)
    m_ss, starts = _single_support_starts(config)
    standing_end, refs = _zmp_references(designs)
    weight = config.robot.mass_kg * config.planner.gravity_mps2
    if config.planner.iamr_mode == "multibody":
        designs = lipm_boundaries(config, designs, starts, m_ss, refs, u / weight)
    singles = [
        solve_single_support(
            config,
            d.com_start_support,
            d.com_end_support,
            d.zmp_support,
            d.lipm_velocity_start,
            u[i0 : i0 + m_ss + 1],
        )
        for d, i0 in zip(designs, starts, strict=True)
    ]
    joins = _Joins(config, refs, u, weight)
    phases = _phase_list(config, designs, singles, starts, m_ss, standing_end, joins)
    samples = _Samples(config, u.shape[0])
    i0 = 0
    for idx, (kind, item) in enumerate(phases):
        if kind == "double":
            i0 += samples.double(i0, item, final=idx == len(phases) - 1, u=u)
        else:
            assert i0 == starts[item]
            i0 += samples.single(i0, designs[item], singles[item], m_ss)
    return samples.pattern(config)


def _iamr_input(config: Config, iamr_input: ArrayLike | None) -> NDArray[np.float64]:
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
    n = sample_count(config)
    u = np.zeros((n, 2)) if iamr_input is None else np.asarray(iamr_input, dtype=float)
    if u.shape != (n, 2) or not np.all(np.isfinite(u)):
        raise ValueError(f"iamr_input must be finite of shape ({n}, 2): got {u.shape}")
    return u


def _single_support_starts(config: Config) -> tuple[int, list[int]]:
    """Samples per single support, and the first sample of each."""
    gait, dt = config.gait, config.planner.dt_s
    m_ss = round(gait.single_support_s / dt)
    starts = [
        round((gait.start_s + k * (gait.single_support_s + gait.double_support_s)) / dt)
        for k in range(gait.steps)
    ]
    return m_ss, starts


def _zmp_references(
    designs: list[StepDesign],
) -> tuple[NDArray[np.float64], list[NDArray[np.float64]]]:
    """The standing end's (3, 2) CoM state and the ZMP references at the double supports' ends.

    The references, world frame [m]: standing over the midpoint of the soles, then each
    single support's constant reference, then standing at the end.
    """
    standing_end = np.zeros((3, 2))
    standing_end[0] = [designs[-1].sole_world[0], 0.0]
    refs = [np.zeros(2), *[d.zmp_support + d.sole_world[:2] for d in designs]]
    refs.append(standing_end[0].copy())
    return standing_end, refs


class _Joins:
    """The double supports that join the walk's states (the IAMR mode's kind)."""

    def __init__(
        self, config: Config, refs: list[NDArray[np.float64]], u: NDArray[np.float64],
        weight: float,
    ) -> None:  # fmt: skip
        self.config, self.refs, self.u, self.weight = config, refs, u, weight

    def __call__(
        self, start: NDArray[np.float64], end: NDArray[np.float64], T: float, i0: int, k: int
    ) -> DoubleSupport:
        """The double support of ``T`` from ``start`` to ``end`` (CoM states).

        It begins at sample ``i0``, between the ZMP references ``k`` and ``k + 1``.
        """
        gait, planner = self.config.gait, self.config.planner
        z, g, dt = self.config.robot.com_height_m, planner.gravity_mps2, planner.dt_s
        refs = self.refs
        if planner.iamr_mode == "multibody":
            # Fit the ZMP, with the robot's L̇, to a smooth path between the references.
            m = round(T / dt)
            tau = np.arange(m + 1) * dt
            blend = smoothstep(np.arange(m + 1, dtype=float) / m)[0][:, None]
            path = (1.0 - blend) * refs[k] + blend * refs[k + 1]
            ldot = self.u[i0 : i0 + m + 1]
            target = path + np.column_stack([ldot[:, 1], -ldot[:, 0]]) / self.weight
            return fit_double_support(
                start, end, T, com_height=z, gravity=g, tau=tau, zmp_target=target
            )
        mid = None
        if gait.double_support_order == 6:
            mid = 0.5 * (_point_mass_zmp(start, z, g) + _point_mass_zmp(end, z, g))
        return plan_double_support(start, end, T, com_height=z, gravity=g, mid_zmp=mid)


def _phase_list(
    config: Config,
    designs: list[StepDesign],
    singles: list[SingleSupport],
    starts: list[int],
    m_ss: int,
    standing_end: NDArray[np.float64],
    transition: _Joins,
) -> list[tuple[str, Any]]:
    """The walk's phases in order: ("double", DoubleSupport) or ("single", index)."""
    gait = config.gait
    first = _world_state(designs[0], singles[0], 0)
    phases: list[tuple[str, Any]] = [
        ("double", transition(np.zeros((3, 2)), first, gait.start_s, 0, 0))
    ]
    for k, (d, ss) in enumerate(zip(designs, singles, strict=True)):
        phases.append(("single", k))
        i_end = starts[k] + m_ss
        if k + 1 < len(designs):
            nxt = _world_state(designs[k + 1], singles[k + 1], 0)
            between = transition(_world_state(d, ss, -1), nxt, gait.double_support_s, i_end, k + 1)
            phases.append(("double", between))
    i_end = starts[-1] + m_ss
    stop = transition(_world_state(designs[-1], singles[-1], -1), standing_end, gait.stop_s,
                      i_end, len(designs))  # fmt: skip
    phases.append(("double", stop))
    return phases


class _Samples:
    """The pattern's arrays, filled phase by phase."""

    def __init__(self, config: Config, n: int) -> None:
        gait, dt = config.gait, config.planner.dt_s
        self.config = config
        self.t = np.arange(n, dtype=float) * dt
        self.com_pos = np.zeros((n, 3))
        self.com_pos[:, 2] = config.robot.com_height_m
        self.com_vel = np.zeros((n, 3))
        self.com_acc = np.zeros((n, 3))
        self.zmp_ref = np.zeros((n, 2))
        self.iamr = np.zeros((n, 2))
        self.support = np.zeros(n, dtype=np.int64)
        self.feet = {
            "left": np.tile([0.0, gait.step_width_m / 2, 0.0], (n, 1)),
            "right": np.tile([0.0, -gait.step_width_m / 2, 0.0], (n, 1)),
        }
        self.current = {side: self.feet[side][0].copy() for side in ("left", "right")}
        self.meta_phases: list[dict[str, Any]] = []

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
        sl = slice(i0, i0 + m)
        self.com_pos[sl, :2] = ss.com_support[:m, 0, :2] + d.sole_world[:2]
        self.com_vel[sl, :2] = ss.com_support[:m, 1, :2]
        self.com_acc[sl, :2] = ss.com_support[:m, 2, :2]
        self.zmp_ref[sl] = d.zmp_support + d.sole_world[:2]
        self.iamr[sl] = ss.iamr[:m, :2]
        self.support[sl] = SUPPORT_LEFT if d.support == "left" else SUPPORT_RIGHT
        swing_side = "right" if d.support == "left" else "left"
        self.feet[d.support][sl] = d.sole_world
        swing = swing_trajectory(
            d.swing_from_world,
            d.swing_to_world,
            gait.foot_height_m,
            gait.single_support_s,
            np.arange(m) * dt,
            rise=gait.swing_rise_s / gait.single_support_s,
        )
        self.feet[swing_side][sl] = swing[:, 0]
        self.current[d.support] = d.sole_world.copy()
        self.current[swing_side] = d.swing_to_world.copy()
        self.meta_phases.append(_single_meta(i0, m, dt, d, ss))
        return m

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
            "steps": config.gait.steps,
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
        )


def _single_meta(i0: int, m: int, dt: float, d: StepDesign, ss: SingleSupport) -> dict[str, Any]:
    """A single support's entry in the pattern's ``phases`` meta."""
    th0, ph0, dth0, dph0 = ss.spherical[0, :4]
    return {
        "kind": "single",
        "t_start": i0 * dt,
        "t_end": (i0 + m) * dt,
        "support": d.support,
        "sole_center": d.sole_world.tolist(),
        "zmp_support": d.zmp_support.tolist(),
        "com_init_support": ss.com_init_support.tolist(),
        "com_end_support": d.com_end_support.tolist(),
        "theta0": float(th0),
        "phi0": float(ph0),
        "dtheta0": float(dth0),
        "dphi0": float(dph0),
        "shooting_evaluations": ss.iterations,
    }
