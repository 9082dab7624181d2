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

import dataclasses
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ezr._version import __version__
from ezr.errors import ConfigError
from ezr.params import Config
from ezr.pattern import SUPPORT_DOUBLE, SUPPORT_LEFT, SUPPORT_RIGHT, Pattern
from ezr.planning.double_support import DoubleSupport, fit_double_support, plan_double_support
from ezr.planning.footsteps import StepDesign, design_steps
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


def _zmp_path(
    n: int, starts: list[int], m_ss: int, refs: list[NDArray[np.float64]]
) -> NDArray[np.float64]:
    """(n, 2) continuous ZMP reference: constant in single support, smoothstep between."""
    path = np.empty((n, 2))
    ends = [0, *[i + m_ss for i in starts]]
    begins = [*starts, n - 1]
    for k, (a, b) in enumerate(zip(ends, begins, strict=True)):
        blend = smoothstep((np.arange(a, b + 1) - a) / max(b - a, 1))[0][:, None]
        path[a : b + 1] = (1.0 - blend) * refs[k] + blend * refs[k + 1]
        if k < len(starts):
            path[b : b + m_ss + 1] = refs[k + 1]
    return path


def _lipm_boundaries(
    config: Config,
    designs: list[StepDesign],
    starts: list[int],
    m_ss: int,
    refs: list[NDArray[np.float64]],
    shift: NDArray[np.float64],
) -> list[StepDesign]:
    """Single-support boundaries of the ``multibody`` mode from the whole walk's LIPM.

    With the robot's IAMR as an input and no one-body term, the single-support ZMP
    equations (13) are the linear inverted pendulum ``x − (z/g) ẍ = X + L̇y/(m g)``. This
    solves that equation over the whole walk at once (second-order differences, the ends
    at the standing ZMP) for a ZMP reference that is constant in single support and
    moves smoothly between the feet in double support, and takes the CoM at the start
    and end of every single support from it. A double support whose ends come from this
    solution can keep its ZMP on that path (:func:`ezr.planning.double_support.fit_double_support`);
    the gait designer's boundaries, made for a ZMP that jumps between the feet, cannot
    when the double support is short or the swing leg's momentum large.

    Args:
        config: the parameters.
        designs: the gait designer's steps (footsteps and ZMP references are kept).
        starts: first sample of each single support.
        m_ss: samples per single support.
        refs: ZMP references, standing start, each step, standing end (world) [m].
        shift: (N, 2) ZMP shift of the IAMR input, ``(L̇x, L̇y) / (m g)`` [m].

    Returns:
        The designs with new ``com_start_support``, ``com_end_support`` and
        ``lipm_velocity_start``.
    """
    from scipy.linalg import solve_banded

    z, g, dt = config.robot.com_height_m, config.planner.gravity_mps2, config.planner.dt_s
    n = shift.shape[0]
    target = _zmp_path(n, starts, m_ss, refs)
    target[:, 0] += shift[:, 1]
    target[:, 1] -= shift[:, 0]
    c = z / (g * dt * dt)
    bands = np.zeros((3, n))
    bands[0, 2:] = -c
    bands[1, 1:-1] = 1.0 + 2.0 * c
    bands[2, :-2] = -c
    bands[1, 0] = bands[1, -1] = 1.0  # standing: the CoM over the ZMP at both ends
    com = solve_banded((1, 1), bands, target)
    out = []
    for d, i0 in zip(designs, starts, strict=True):
        sole = d.sole_world[:2]
        velocity = (com[i0 + 1] - com[i0 - 1]) / (2.0 * dt)
        out.append(
            dataclasses.replace(
                d,
                com_start_support=com[i0] - sole,
                com_end_support=com[i0 + m_ss] - sole,
                lipm_velocity_start=velocity,
            )
        )
    return out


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
    if config.planner.iamr_mode == "multibody" and iamr_input is None:
        raise ConfigError(
            "iamr_mode='multibody' needs the robot's centroidal L̇ as iamr_input: plan it with "
            "ezr.plan or ezr.consistency.plan_multibody, which iterate with the robot model"
        )
    gait, robot, planner = config.gait, config.robot, config.planner
    z, g, dt = robot.com_height_m, planner.gravity_mps2, planner.dt_s
    n = sample_count(config)
    u = np.zeros((n, 2)) if iamr_input is None else np.asarray(iamr_input, dtype=float)
    if u.shape != (n, 2) or not np.all(np.isfinite(u)):
        raise ValueError(f"iamr_input must be finite of shape ({n}, 2): got {u.shape}")
    designs = design_steps(config)
    m_ss = round(gait.single_support_s / dt)
    starts = [
        round((gait.start_s + k * (gait.single_support_s + gait.double_support_s)) / dt)
        for k in range(gait.steps)
    ]
    standing_end = np.zeros((3, 2))
    standing_end[0] = [designs[-1].sole_world[0], 0.0]
    # ZMP references at the ends of every double support, world frame: standing over the
    # midpoint of the soles, then each single support's constant reference.
    refs = [np.zeros(2), *[d.zmp_support + d.sole_world[:2] for d in designs]]
    refs.append(standing_end[0].copy())
    weight = robot.mass_kg * g
    if planner.iamr_mode == "multibody":
        designs = _lipm_boundaries(config, designs, starts, m_ss, refs, u / weight)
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

    standing_start = np.zeros((3, 2))
    last = designs[-1]
    standing_end = np.zeros((3, 2))
    standing_end[0] = [last.sole_world[0], 0.0]

    weight = robot.mass_kg * g
    # ZMP references at the ends of every double support, world frame: standing over the
    # midpoint of the soles, then each single support's constant reference.
    refs = [np.zeros(2), *[d.zmp_support + d.sole_world[:2] for d in designs]]
    refs.append(standing_end[0].copy())

    def transition(
        start: NDArray[np.float64], end: NDArray[np.float64], T: float, i0: int, k: int
    ) -> DoubleSupport:
        if planner.iamr_mode == "multibody":
            # Fit the ZMP, with the robot's L̇, to a smooth path between the references.
            m = round(T / dt)
            tau = np.arange(m + 1) * dt
            blend = smoothstep(np.arange(m + 1, dtype=float) / m)[0][:, None]
            path = (1.0 - blend) * refs[k] + blend * refs[k + 1]
            ldot = u[i0 : i0 + m + 1]
            target = path + np.column_stack([ldot[:, 1], -ldot[:, 0]]) / weight
            return fit_double_support(
                start, end, T, com_height=z, gravity=g, tau=tau, zmp_target=target
            )
        mid = None
        if gait.double_support_order == 6:
            mid = 0.5 * (_point_mass_zmp(start, z, g) + _point_mass_zmp(end, z, g))
        return plan_double_support(start, end, T, com_height=z, gravity=g, mid_zmp=mid)

    # Phase list: ("double", DoubleSupport) or ("single", index).
    first = _world_state(designs[0], singles[0], 0)
    phases: list[tuple[str, Any]] = [
        ("double", transition(standing_start, first, gait.start_s, 0, 0))
    ]
    for k, (d, ss) in enumerate(zip(designs, singles, strict=True)):
        phases.append(("single", k))
        i_end = starts[k] + m_ss
        if k + 1 < len(designs):
            nxt = _world_state(designs[k + 1], singles[k + 1], 0)
            between = transition(_world_state(d, ss, -1), nxt, gait.double_support_s, i_end, k + 1)
            phases.append(("double", between))
    i_end = starts[-1] + m_ss
    stop = transition(_world_state(last, singles[-1], -1), standing_end, gait.stop_s, i_end,
                      len(designs))  # fmt: skip
    phases.append(("double", stop))

    t = np.arange(n, dtype=float) * dt
    com_pos = np.zeros((n, 3))
    com_pos[:, 2] = z
    com_vel = np.zeros((n, 3))
    com_acc = np.zeros((n, 3))
    zmp_ref = np.zeros((n, 2))
    iamr = np.zeros((n, 2))
    support = np.zeros(n, dtype=np.int64)
    feet = {
        "left": np.tile([0.0, gait.step_width_m / 2, 0.0], (n, 1)),
        "right": np.tile([0.0, -gait.step_width_m / 2, 0.0], (n, 1)),
    }
    current = {"left": feet["left"][0].copy(), "right": feet["right"][0].copy()}
    meta_phases: list[dict[str, Any]] = []

    i0 = 0
    for idx, (kind, item) in enumerate(phases):
        final = idx == len(phases) - 1
        if kind == "double":
            ds: DoubleSupport = item
            m = round(ds.duration / dt)
            count = m + 1 if final else m
            state = ds.evaluate(np.arange(count) * dt)
            sl = slice(i0, i0 + count)
            com_pos[sl, :2], com_vel[sl, :2], com_acc[sl, :2] = (
                state[:, 0],
                state[:, 1],
                state[:, 2],
            )
            # The ZMP of the polynomial CoM motion with the IAMR input, (13).
            zmp_ref[sl] = state[:, 0] - z / g * state[:, 2]
            zmp_ref[sl, 0] -= u[sl, 1] / (robot.mass_kg * g)
            zmp_ref[sl, 1] += u[sl, 0] / (robot.mass_kg * g)
            iamr[sl] = u[sl]
            support[sl] = SUPPORT_DOUBLE
            for side in ("left", "right"):
                feet[side][sl] = current[side]
            meta_phases.append(
                {
                    "kind": "double",
                    "t_start": i0 * dt,
                    "t_end": (i0 + m) * dt,
                    "support": None,
                    "sole_center": None,
                    "order": int(ds.polys[0].degree()),
                }
            )
        else:
            d, ss = designs[item], singles[item]
            m = m_ss
            assert i0 == starts[item]
            sl = slice(i0, i0 + m)
            com_pos[sl, :2] = ss.com_support[:m, 0, :2] + d.sole_world[:2]
            com_vel[sl, :2] = ss.com_support[:m, 1, :2]
            com_acc[sl, :2] = ss.com_support[:m, 2, :2]
            zmp_ref[sl] = d.zmp_support + d.sole_world[:2]
            iamr[sl] = ss.iamr[:m, :2]
            support[sl] = SUPPORT_LEFT if d.support == "left" else SUPPORT_RIGHT
            swing_side = "right" if d.support == "left" else "left"
            feet[d.support][sl] = d.sole_world
            swing = swing_trajectory(
                d.swing_from_world,
                d.swing_to_world,
                gait.foot_height_m,
                gait.single_support_s,
                np.arange(m) * dt,
                rise=gait.swing_rise_s / gait.single_support_s,
            )
            feet[swing_side][sl] = swing[:, 0]
            current[d.support] = d.sole_world.copy()
            current[swing_side] = d.swing_to_world.copy()
            th0, ph0, dth0, dph0 = ss.spherical[0, :4]
            meta_phases.append(
                {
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
            )
        i0 += m

    meta = {
        "version": __version__,
        "iamr_mode": planner.iamr_mode,
        "dt": dt,
        "gravity": g,
        "mass": robot.mass_kg,
        "com_height": z,
        "inertia_init": [list(row) for row in robot.inertia_kgm2],
        "steps": gait.steps,
        "phases": meta_phases,
    }
    return Pattern(
        t=t,
        com_pos=com_pos,
        com_vel=com_vel,
        com_acc=com_acc,
        zmp_ref=zmp_ref,
        foot_left=feet["left"],
        foot_right=feet["right"],
        support=support,
        iamr=iamr,
        meta=meta,
        config=config,
    )
