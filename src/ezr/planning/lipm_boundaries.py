"""The ``multibody`` mode's single-support boundaries from the whole walk's LIPM.

With the robot's IAMR as an input, :func:`lipm_boundaries` solves the linear inverted
pendulum over the whole walk at once for a ZMP reference that is constant in single
support and moves smoothly between the feet in double support, and takes every single
support's boundary CoM from it (:mod:`ezr.planning.planner` uses them).
"""

from __future__ import annotations

import dataclasses

import numpy as np
from numpy.typing import NDArray

from ezr.params import Config
from ezr.planning.footsteps import StepDesign
from ezr.planning.frames import to_support, to_world
from ezr.planning.sampling import tridiagonal_solve, zmp_path_samples

__all__ = ["lipm_boundaries", "lipm_com", "lipm_coms", "zmp_ends", "zmp_travels"]


def zmp_travels(config: Config, designs: list[StepDesign]) -> list[NDArray[np.float64]] | None:
    """Each single support's heel-to-toe ZMP travel in the world, None if the ZMP holds still.

    ``zmp_travel_m`` along the support sole's heading.
    """
    travel = config.gait.zmp_travel_m
    if travel == 0.0:
        return None
    return [to_world(d.yaw, np.array([travel, 0.0])) for d in designs]


def zmp_ends(
    refs: list[NDArray[np.float64]], travels: list[NDArray[np.float64]] | None
) -> tuple[list[NDArray[np.float64]], list[NDArray[np.float64]]]:
    """Where the ZMP arrives at each reference and where it leaves it.

    The references are the standing start, each single support's (the middle of a moving
    ZMP) and the standing end; a single support's ZMP arrives half its travel behind its
    reference and leaves half its travel ahead.
    """
    arrive, leave = list(refs), list(refs)
    for k, travel in enumerate(travels or []):
        arrive[k + 1], leave[k + 1] = refs[k + 1] - 0.5 * travel, refs[k + 1] + 0.5 * travel
    return arrive, leave


def _zmp_path(
    n: int,
    starts: list[int],
    m_ss: list[int],
    refs: list[NDArray[np.float64]],
    travels: list[NDArray[np.float64]] | None = None,
) -> NDArray[np.float64]:
    """(n, 2) continuous ZMP reference: smoothstep between the feet.

    In single support it is constant, or moves at a constant rate heel to toe.
    """
    ends = [0, *[i + m for i, m in zip(starts, m_ss, strict=True)]]
    begins = [*starts, n - 1]
    arrive, leave = zmp_ends(refs, travels)
    moving = np.zeros((0, 2)) if travels is None else np.array(travels)
    index = np.array(ends, dtype=np.int64), np.array(begins, dtype=np.int64)
    path: NDArray[np.float64] = zmp_path_samples(
        n, *index, np.array(leave), np.array(arrive), np.array(refs), moving,
        np.array(m_ss, dtype=np.int64),
    )  # fmt: skip
    return path


def lipm_com(
    config: Config,
    starts: list[int],
    m_ss: list[int],
    refs: list[NDArray[np.float64]],
    shift: NDArray[np.float64],
    com_start: NDArray[np.float64] | None = None,
    travels: list[NDArray[np.float64]] | None = None,
) -> NDArray[np.float64]:
    """(N, 2) the whole walk's LIPM CoM for the ZMP path of ``refs`` plus ``shift``.

    The linear inverted pendulum ``x − (z/g) ẍ = target`` by second-order differences,
    the CoM over the ZMP at both ends (standing), the target constant in each single
    support and a smoothstep between consecutive references (see :func:`lipm_boundaries`).

    Args:
        config: the parameters.
        starts: first sample of each single support.
        m_ss: samples of each single support.
        refs: ZMP references, standing start, each step, standing end (world) [m].
        shift: (N, 2) ZMP shift of the IAMR input, ``(L̇x, L̇y) / (m g)`` [m].
        com_start: (2,) the CoM at the first sample, for a walk that starts moving
            (default: standing, over the first reference).
        travels: each single support's heel-to-toe ZMP travel (:func:`zmp_travels`);
            None holds the ZMP at its reference.
    """
    return lipm_coms(config, starts, m_ss, [refs], shift, com_start, travels)[0]


def lipm_coms(
    config: Config,
    starts: list[int],
    m_ss: list[int],
    ref_sets: list[list[NDArray[np.float64]]],
    shift: NDArray[np.float64],
    com_start: NDArray[np.float64] | None = None,
    travels: list[NDArray[np.float64]] | None = None,
) -> list[NDArray[np.float64]]:
    """:func:`lipm_com` of several sets of references, in one banded solve.

    Each (N, 2) CoM is the one :func:`lipm_com` gives for its set, to the bit (the
    matrix is factored once, and each column solved as alone), by
    :func:`ezr.planning.sampling.tridiagonal_solve`.
    """
    z, g, dt = config.robot.com_height_m, config.planner.gravity_mps2, config.planner.dt_s
    n = shift.shape[0]
    targets = []
    for refs in ref_sets:
        target = _zmp_path(n, starts, m_ss, refs, travels)
        target[:, 0] += shift[:, 1]
        target[:, 1] -= shift[:, 0]
        if com_start is not None:
            target[0] = com_start
        targets.append(target)
    c = z / (g * dt * dt)
    lower, upper = np.full(n - 1, -c), np.full(n - 1, -c)
    diagonal = np.full(n, 1.0 + 2.0 * c)
    diagonal[0] = diagonal[-1] = 1.0  # standing: the CoM over the ZMP at both ends
    upper[0] = lower[-1] = 0.0
    result = tridiagonal_solve(lower, diagonal, upper, np.hstack(targets))
    return [result[:, 2 * k : 2 * k + 2] for k in range(len(ref_sets))]


def lipm_boundaries(
    config: Config,
    designs: list[StepDesign],
    starts: list[int],
    m_ss: list[int],
    refs: list[NDArray[np.float64]],
    shift: NDArray[np.float64],
    com_start: NDArray[np.float64] | None = None,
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
        m_ss: samples of each single support.
        refs: ZMP references, standing start, each step, standing end (world) [m].
        shift: (N, 2) ZMP shift of the IAMR input, ``(L̇x, L̇y) / (m g)`` [m].
        com_start: (2,) the CoM at the start of a walk that starts moving (None: standing).

    Returns:
        The designs with new ``com_start_support``, ``com_end_support`` and
        ``lipm_velocity_start`` (in each support sole's turned frame).
    """
    dt = config.planner.dt_s
    com = lipm_com(config, starts, m_ss, refs, shift, com_start, zmp_travels(config, designs))
    out = []
    for d, i0, m in zip(designs, starts, m_ss, strict=True):
        sole = d.sole_world[:2]
        velocity = (com[i0 + 1] - com[i0 - 1]) / (2.0 * dt)
        out.append(
            dataclasses.replace(
                d,
                com_start_support=to_support(d.yaw, com[i0] - sole),
                com_end_support=to_support(d.yaw, com[i0 + m] - sole),
                lipm_velocity_start=to_support(d.yaw, velocity),
            )
        )
    return out
