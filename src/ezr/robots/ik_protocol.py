"""What every CoM-based IK of :mod:`ezr.robots` gives and promises.

:class:`IKResult` is the joint motion of a pattern; :class:`InverseKinematics` the
methods the planner, the ``multibody`` iteration and the stabilizer call, which the
paper's heuristic IK (:class:`ezr.robots.ik.CoMIK`) and the generic leg IK
(:class:`ezr.robots.leg_ik.LegIK`) both implement (:func:`ezr.robots.leg_ik.make_ik`
returns one of them).

Turning walks give every method an optional ``yaw`` (N, 3): the pelvis heading and the
two soles' yaws about the world's vertical, ``(pelvis, left sole, right sole)`` [rad].
The soles stay level and the pelvis upright (yaw only); without it (``None``) both face
+x and the results are those of straight walking, exactly.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["MIN_KNEE_RAD", "IKResult", "IKSeries", "InverseKinematics", "level_quats",
           "yaw_quats"]  # fmt: skip

_FloatArray = NDArray[np.float64]

#: The least knee bend the CoM-based IK accepts [rad]: the straight knee. It is the leg's
#: singular posture, where the Jacobian loses the rank that moves the hip along the leg;
#: the solves reach it (Newton-Raphson, damped by Levenberg-Marquardt where its step
#: fails) and refuse a hyperextended knee.
MIN_KNEE_RAD = 0.0


@dataclass(frozen=True)
class IKResult:
    """Joint motion of a whole walking pattern.

    Attributes:
        t: (N,) sample times [s].
        q: (N, 13) joint angles in model joint order (:data:`ezr.robots.model.JOINT_NAMES`) [rad].
        base_pos: (N, 3) pelvis (free joint ``root``) position in the world frame [m].
        base_quat: (N, 4) pelvis orientation (w, x, y, z) in the world frame: its yaw
            (:func:`yaw_quats`), the identity without one.
        iterations: (N,) Newton-Raphson iterations used per sample.
    """

    t: _FloatArray
    q: _FloatArray
    base_pos: _FloatArray
    base_quat: _FloatArray
    iterations: NDArray[np.int64]

    @property
    def qpos(self) -> _FloatArray:
        """(N, 20) MuJoCo ``qpos`` rows: base position, base quaternion, joint angles."""
        return np.hstack([self.base_pos, self.base_quat, self.q])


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


class InverseKinematics(Protocol):
    """A CoM-based IK: joint angles and pelvis position that put the CoM and soles on targets.

    Targets are world frame [m]; the soles are level and face +x, or the yaws of
    ``yaw`` (module docstring) and the pitches of ``pitch``; joint angles are in the
    robot's joint order (``Robot.joint_names``) [rad].
    """

    def solve_pattern(
        self,
        t: ArrayLike,
        com_pos: ArrayLike,
        foot_left: ArrayLike,
        foot_right: ArrayLike,
        *,
        q_guess: ArrayLike | None = None,
        yaw: ArrayLike | None = None,
        pitch: ArrayLike | None = None,
    ) -> IKResult:
        """Joint motion of a whole pattern, warm-started sample to sample.

        Args:
            t: (N,) sample times [s].
            com_pos: (N, 3) whole-body CoM targets [m].
            foot_left: (N, 3) left sole centers [m].
            foot_right: (N, 3) right sole centers [m].
            q_guess: (N, nj) a nearby joint motion to start every sample from [rad].
            yaw: (N, 3) pelvis, left sole and right sole yaw, world frame [rad]; facing +x
                when omitted.
            pitch: (N, 2) left and right soles' pitch about their lateral axes, toe down
                positive [rad]; level when omitted.

        Raises:
            KinematicsError: a sample is unreachable or singular.
        """
        ...

    def series(
        self,
        t: ArrayLike,
        com_pos: ArrayLike,
        foot_left: ArrayLike,
        foot_right: ArrayLike,
        *,
        yaw: ArrayLike | None = None,
        pitch: ArrayLike | None = None,
    ) -> IKSeries:
        """:meth:`solve_pattern` without ``q_guess``, solved a stretch at a time.

        The stretches together are that solve's rows, to the bit
        (:mod:`ezr.robots.ik_series`).
        """
        ...

    def solve_sample(
        self,
        com: _FloatArray,
        foot_left: _FloatArray,
        foot_right: _FloatArray,
        q_guess: _FloatArray,
        base_guess: _FloatArray | None = None,
        *,
        yaw: _FloatArray | None = None,
        pitch: _FloatArray | None = None,
    ) -> tuple[_FloatArray, _FloatArray]:
        """One sample from a guess, for online use: joint angles (nj,), pelvis (3,).

        Args:
            com: (3,) CoM target [m].
            foot_left: (3,) left sole center [m].
            foot_right: (3,) right sole center [m].
            q_guess: (nj,) joint angles to start from [rad].
            base_guess: (3,) pelvis position to start from [m], where the IK uses one.
            yaw: (3,) pelvis, left sole and right sole yaw [rad]; facing +x when omitted.
            pitch: (2,) left and right soles' pitch [rad]; level when omitted.

        Raises:
            KinematicsError: the target is unreachable or singular.
        """
        ...

    def newton_step(
        self,
        t: ArrayLike,
        com_pos: ArrayLike,
        foot_left: ArrayLike,
        foot_right: ArrayLike,
        q_guess: ArrayLike,
        base_guess: ArrayLike | None = None,
        *,
        yaw: ArrayLike | None = None,
        pitch: ArrayLike | None = None,
    ) -> tuple[IKResult, _FloatArray]:
        """One Newton step per sample from a nearby motion, and each guess's residual (N,) [m].

        Args:
            t: (N,) sample times [s].
            com_pos: (N, 3) whole-body CoM targets [m].
            foot_left: (N, 3) left sole centers [m].
            foot_right: (N, 3) right sole centers [m].
            q_guess: (N, nj) the motion to step from [rad].
            base_guess: (N, 3) its pelvis positions [m], where the IK uses them.
            yaw: (N, 3) pelvis, left sole and right sole yaw [rad]; facing +x when omitted.
            pitch: (N, 2) left and right soles' pitch [rad]; level when omitted.

        Raises:
            KinematicsError: a guess is singular.
        """
        ...


def level_quats(n: int) -> _FloatArray:
    """(n, 4) identity quaternions (w, x, y, z): the pelvis upright and facing +x."""
    quats = np.zeros((n, 4))
    quats[:, 0] = 1.0
    return quats


def yaw_quats(psi: ArrayLike) -> _FloatArray:
    """(n, 4) quaternions (w, x, y, z) of the pelvis upright, turned by ``psi`` (n,) [rad]."""
    half = 0.5 * np.asarray(psi, dtype=float)
    quats = np.zeros((half.shape[0], 4))
    quats[:, 0] = np.cos(half)
    quats[:, 3] = np.sin(half)
    return quats
