"""CoM-based inverse kinematics (paper Sec. II-C, equations (17)-(19)).

Under the heuristic (17) (:mod:`ezr.robots.heuristic`: hip yaws and waist set, both soles
kept level) six joint angles remain, ``Q = [q2 q3 q5 q8 q9 q11]`` (right hip roll, hip
pitch, ankle pitch, then the left ones) [rad], found by Newton-Raphson so that
``P = [P_CR, P_LR]`` [m] matches its target (18): ``P_CR`` is the true multibody CoM
relative to the right sole center and ``P_LR`` the left sole center relative to the
right one, both in the pelvis's axes. Left support targets ``P_CL, P_RL`` are converted
with (19).

Walking straight, the hip yaws are zero and the pelvis is level and faces +x (its axes
are the world's). Turning (the ``yaw`` of :mod:`ezr.robots.ik_protocol`), each hip yaw is
its sole's yaw relative to the pelvis, the pelvis stays upright at its own yaw ψ, the
targets are turned into its axes, ``R_z(ψ)ᵀ P`` (:mod:`ezr.robots.heading`), and its
position back into the world.

Forward kinematics, the whole-body CoM and the analytic Jacobian are computed in numba
from the kinematic tree extracted from the ``MjModel`` (body offsets, joint axes, masses,
CoMs); ``tests/test_ik.py`` checks them against MuJoCo's ``mj_kinematics``,
``mj_jacSubtreeCom`` and ``mj_jacSite``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ezr.errors import KinematicsError
from ezr.robots import heading as _heading
from ezr.robots.heading import checked_pitch, checked_targets, checked_yaw, pelvis_pose
from ezr.robots.heuristic import HEURISTIC_MAP, expand_heuristic, reduce_heuristic
from ezr.robots.ik_damped import solve_series
from ezr.robots.ik_kernel import (
    _FREE,
    _STATUS_OK,
    _expand_rows,
    _residual_jacobian,
    sample_settings,
)
from ezr.robots.ik_protocol import MIN_KNEE_RAD, IKResult, IKSeries, level_quats
from ezr.robots.ik_series import comik_series
from ezr.robots.ik_steps import _solve_sample, failure, newton_series
from ezr.robots.tree import KinematicTree, _kinematics, kinematic_tree

if TYPE_CHECKING:
    import mujoco

__all__ = ["HEURISTIC_MAP", "CoMIK", "IKResult", "KinematicTree", "expand_heuristic",
           "kinematic_tree", "level_quats", "reduce_heuristic"]  # fmt: skip

_FloatArray = NDArray[np.float64]


class CoMIK:
    """CoM-based inverse kinematics of the MARI-3 model under the heuristic (17).

    Args:
        model: the MuJoCo model (``ezr.robots.model.load_model()`` when omitted): a floating
            pelvis (body 1, free joint first) followed by the 13 hinges of
            :data:`ezr.robots.model.JOINT_NAMES`, and sites ``right_sole`` and ``left_sole``.
        tol_m: convergence threshold on the largest residual component [m].
        max_iter: Newton-Raphson iterations allowed per sample.
        damped_iter: Levenberg-Marquardt iterations of the planning solves' fallback for a
            sample Newton-Raphson does not solve (a straight knee or a target out of
            reach; the online :meth:`solve_sample` has none: a tick's time is bounded).
        max_step_rad: largest joint change of one Newton step [rad] (step clipping).
        min_knee_rad: smallest knee flexion accepted [rad]; the straight knee (0, the
            default) is the leg's singular posture, which the damped steps solve.
        max_cond: the condition number of the (6, 6) Jacobian, in the 1-norm
            ``‖J‖₁ ‖J⁻¹‖₁`` (within a factor of 6 of the 2-norm one, and cheap), past which
            :meth:`newton_step` takes the damped step. A converged solution is accepted
            at any condition (it reproduces its target; near the straight knee the
            condition grows as the bend's inverse). These are fixed at construction (the
            per-tick solve keeps a copy).
    """

    def __init__(
        self,
        model: mujoco.MjModel | None = None,
        *,
        tol_m: float = 1e-9,
        max_iter: int = 50,
        damped_iter: int = 200,
        max_step_rad: float = 0.3,
        min_knee_rad: float = MIN_KNEE_RAD,
        max_cond: float = 1e4,
    ) -> None:
        import mujoco

        from ezr.robots.model import JOINT_NAMES, load_model

        if model is None:
            model = load_model(scene=False)
        self.model = model
        self.tol_m, self.max_iter, self.damped_iter = float(tol_m), int(max_iter), int(damped_iter)
        self.max_step_rad, self.min_knee_rad = float(max_step_rad), float(min_knee_rad)
        self.max_cond = float(max_cond)
        self._limits = (self.max_iter, self.damped_iter, self.min_knee_rad)

        names = tuple(model.joint(i).name for i in range(1, model.njnt))
        if model.jnt_type[0] != mujoco.mjtJoint.mjJNT_FREE or names != JOINT_NAMES:
            raise KinematicsError(
                f"model joints are {names}: expected a free joint followed by {JOINT_NAMES}"
            )
        self._tree = kinematic_tree(model)
        self._hmap = np.array(HEURISTIC_MAP, dtype=np.float64)  # writable: the online solve's type
        key = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, "stand")
        bent = expand_heuristic([0.0, -0.4, -0.4, 0.0, -0.4, -0.4])  # without a keyframe
        self.q_stand = model.key_qpos[key, 7:].copy() if key >= 0 else bent
        self._sample = sample_settings(self.tol_m, self.max_iter, self.max_step_rad,
                                       self.min_knee_rad, self._hmap)  # fmt: skip
        self._sample_target = self._sample["target"][0]
        self._tree_group = self._tree.group()
        self._no_yaw, self._level = np.zeros(3), np.zeros(2)

    # ---------------------------------------------------------------- kinematics
    def _com_sites(self, q13: ArrayLike) -> tuple[_FloatArray, _FloatArray]:
        q13 = np.asarray(q13, dtype=float)
        if q13.shape != (13,):
            raise KinematicsError(f"q13 has shape {q13.shape}: expected (13,)")
        com, sites, _, _ = _kinematics(q13, *self._tree, False)
        return com, sites

    def fk(self, q13: ArrayLike) -> tuple[_FloatArray, _FloatArray]:
        """Forward kinematics of ``P`` with the pelvis level (any 13 joint angles).

        Args:
            q13: (13,) joint angles in model joint order [rad].

        Returns:
            ``p_cr`` (3,): whole-body CoM relative to the right sole center [m] and
            ``p_lr`` (3,): left sole center relative to the right sole center [m], both
            in the pelvis's axes.
        """
        com, sites = self._com_sites(q13)
        return com - sites[0], sites[1] - sites[0]

    def com_and_soles(self, q13: ArrayLike) -> tuple[_FloatArray, _FloatArray, _FloatArray]:
        """Whole-body CoM and sole centers in the pelvis frame (pelvis at the origin, level).

        Args:
            q13: (13,) joint angles in model joint order [rad].

        Returns:
            ``com`` (3,), ``right_sole`` (3,) and ``left_sole`` (3,) [m].
        """
        com, sites = self._com_sites(q13)
        return com, sites[0], sites[1]

    def jacobian(self, q6: ArrayLike, hip_yaw: ArrayLike = (0.0, 0.0)) -> _FloatArray:
        """Analytic Jacobian dP/dQ of (18) at ``Q``.

        Args:
            q6: (6,) ``Q = [q2 q3 q5 q8 q9 q11]`` [rad].
            hip_yaw: (2,) right and left hip yaw [rad] (fixed, not unknowns).

        Returns:
            (6, 6) Jacobian [m/rad]; rows ``[P_CR, P_LR]`` (pelvis axes), columns ``Q``.
        """
        q6 = np.asarray(q6, dtype=float)
        if q6.shape != (6,):
            raise KinematicsError(f"q6 has shape {q6.shape}: expected (6,)")
        target = np.zeros(10)
        target[6:8] = hip_yaw
        _, jac, _, _ = _residual_jacobian(q6, target, self._hmap, self._tree)
        return jac

    # ---------------------------------------------------------------- solving
    def _run(
        self,
        targets: _FloatArray,
        q6_start: _FloatArray,
        t: _FloatArray | None,
        predict: bool,
        guesses: _FloatArray | None = None,
        prior: _FloatArray | None = None,
    ) -> tuple[_FloatArray, NDArray[np.int64], _FloatArray]:
        guesses = np.zeros((0, 6)) if guesses is None else guesses
        prior = np.zeros((0, 6)) if prior is None else prior
        q6, iters, sole, fail, status, err = solve_series(
            targets, q6_start, guesses, prior, self.tol_m, self.max_iter, self.damped_iter,
            self.max_step_rad, self.min_knee_rad, predict, self._hmap, self._tree,
        )  # fmt: skip
        if fail >= 0:
            when = f"t={t[fail]:.4f} s (sample {fail})" if t is not None else "the single solve"
            damped = q6[fail] if self.damped_iter > 0 else None
            raise failure(self._limits, when, targets[fail], status, err, damped)
        return q6, iters, sole

    def _start(self, q0: ArrayLike | None) -> _FloatArray:
        q0 = self.q_stand if q0 is None else np.asarray(q0, dtype=float)
        if q0.shape != (13,):
            raise KinematicsError(f"q0 has shape {q0.shape}: expected (13,)")
        return reduce_heuristic(q0)

    def solve(
        self, p_cr: ArrayLike, p_lr: ArrayLike, q0: ArrayLike | None = None
    ) -> tuple[_FloatArray, int]:
        """Solve (18) for the joint angles, right foot as reference.

        Args:
            p_cr: (3,) target CoM relative to the right sole center, world axes [m].
            p_lr: (3,) target left sole center relative to the right sole center [m].
            q0: (13,) initial guess in model joint order [rad]; the ``stand`` keyframe
                when omitted. Only its heuristic coordinates ``Q`` are used.

        Returns:
            ``q13`` (13,) joint angles in model joint order satisfying (17) [rad], and the
            number of Newton-Raphson iterations.

        Raises:
            KinematicsError: the target is unreachable or the solution singular.
        """
        target = np.zeros((1, 10))
        target[0, :3], target[0, 3:6] = _vec3("p_cr", p_cr), _vec3("p_lr", p_lr)
        q6, iters, _ = self._run(target, self._start(q0), None, False)
        return _expand_rows(q6, target)[0], int(iters[0])

    def solve_left(
        self, p_cl: ArrayLike, p_rl: ArrayLike, q0: ArrayLike | None = None
    ) -> tuple[_FloatArray, int]:
        """Solve with the left foot as reference, converting the target with (19).

        Args:
            p_cl: (3,) target CoM relative to the left sole center, world axes [m].
            p_rl: (3,) target right sole center relative to the left sole center [m].
            q0: (13,) initial guess in model joint order [rad] (``stand`` when omitted).

        Returns:
            ``q13`` (13,) joint angles [rad] and the number of iterations.

        Raises:
            KinematicsError: the target is unreachable or the solution singular.
        """
        p_cl = _vec3("p_cl", p_cl)
        p_rl = _vec3("p_rl", p_rl)
        return self.solve(p_cl - p_rl, -p_rl, q0)

    def solve_pattern(
        self,
        t: ArrayLike,
        com_pos: ArrayLike,
        foot_left: ArrayLike,
        foot_right: ArrayLike,
        q0: ArrayLike | None = None,
        q_guess: ArrayLike | None = None,
        *,
        yaw: ArrayLike | None = None,
        pitch: ArrayLike | None = None,
    ) -> IKResult:
        """Joint motion of a whole pattern, warm-started sample to sample.

        Each sample is solved from a linear extrapolation of the two previous solutions;
        the first from ``q0`` (the ``stand`` keyframe by default). With ``q_guess``, every
        sample starts from its own row instead (the joint motion of a nearby pattern, as
        in the ``multibody`` iteration).

        Args:
            t: (N,) sample times [s].
            com_pos: (N, 3) whole-body CoM in the world frame [m].
            foot_left: (N, 3) left sole center in the world frame [m].
            foot_right: (N, 3) right sole center in the world frame [m].
            q0: (13,) initial guess for the first sample [rad].
            q_guess: (N, 13) initial guess of every sample [rad]; only its heuristic
                coordinates ``Q`` are used.
            yaw: (N, 3) pelvis, left sole and right sole yaw in the world frame [rad];
                all facing +x when omitted (the straight walk's solution, exactly).
            pitch: (N, 2) left and right soles' pitch, toe down positive [rad]; level
                when omitted (hip pitch + knee + ankle pitch is the sole's pitch).

        Returns:
            The joint angles and the pelvis pose of every sample: MuJoCo's forward
            kinematics of ``IKResult.qpos`` reproduces ``com_pos``, ``foot_left`` and
            ``foot_right`` (and the sole yaws).

        Raises:
            KinematicsError: a sample is unreachable or singular (the message names its
                time and target).
        """
        t = np.asarray(t, dtype=float)
        if t.ndim != 1:
            raise KinematicsError(f"t has shape {t.shape}: expected (N,)")
        n = t.shape[0]
        com, left, right = checked_targets(n, com_pos=com_pos, foot_left=foot_left,
                                           foot_right=foot_right)  # fmt: skip
        targets, heading = _heading.heuristic_targets(
            com, left, right, checked_yaw(yaw, n), checked_pitch(pitch, n)
        )
        guesses = None
        if q_guess is not None:
            qg = np.asarray(q_guess, dtype=float)
            if qg.shape != (n, 13):
                raise KinematicsError(f"q_guess has shape {qg.shape}: expected ({n}, 13)")
            guesses = np.ascontiguousarray(qg[:, list(_FREE)])
        q6, iters, sole = self._run(targets, self._start(q0), t, True, guesses)
        base_pos, base_quat = pelvis_pose(right, sole, heading)
        return IKResult(t=t, q=_expand_rows(q6, targets), base_pos=base_pos,
                        base_quat=base_quat, iterations=iters)  # fmt: skip

    def series(self, t: ArrayLike, com_pos: ArrayLike, foot_left: ArrayLike,
               foot_right: ArrayLike, *, yaw: ArrayLike | None = None,
               pitch: ArrayLike | None = None) -> IKSeries:  # fmt: skip
        """:meth:`solve_pattern` a stretch at a time (:mod:`ezr.robots.ik_series`)."""
        return comik_series(self, t, com_pos, foot_left, foot_right, yaw, pitch)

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
        """One sample solved from a guess, for online use (no argument checks).

        As :meth:`ezr.robots.ik_protocol.InverseKinematics.solve_sample`, with ``q_guess``
        the (13,) joints; ``base_guess`` is unused (the pelvis follows from the right
        sole) and the pelvis orientation is the yaw ``yaw[0]``; ``pitch`` (2,) the left and
        right soles' pitch.
        """
        q, base, status, err = _solve_sample(
            com, foot_left, foot_right, q_guess, self._no_yaw if yaw is None else yaw,
            self._level if pitch is None else pitch, self._sample, self._tree_group,
        )  # fmt: skip
        if status != _STATUS_OK:
            raise failure(self._limits, "the single solve", self._sample_target[0], status, err)
        return q, base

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
        """One Newton-Raphson step per sample from a nearby joint motion.

        For iterations in which the targets move a little from pass to pass (the
        ``multibody`` planning iteration): the error after the step is of second order in
        the guess's residual, which is returned, so a step from a guess whose residual is
        ``r`` leaves an error of about ``r² / 0.1 m``. A guess with a knee
        past straight is refused; one whose Jacobian's condition passes ``max_cond`` (a
        knee near straight) takes the damped step instead.

        Args:
            t: (N,) sample times [s] (for the error message).
            com_pos: (N, 3) whole-body CoM targets in the world frame [m].
            foot_left: (N, 3) left sole centers [m].
            foot_right: (N, 3) right sole centers [m].
            q_guess: (N, 13) joint motion to step from [rad] (its hip yaws are replaced
                by those of ``yaw``).
            base_guess: its pelvis positions; not needed here (the pelvis follows from
                the right sole), accepted for the interface of the generic leg IK.
            yaw: (N, 3) pelvis, left sole and right sole yaw, world [rad]; all facing +x
                when omitted.
            pitch: (N, 2) left and right soles' pitch [rad]; level when omitted.

        Returns:
            The joint motion after the step (its ``base_pos`` puts the right sole on
            ``foot_right`` to first order in the step; ``iterations`` is 1) and the residual
            (N,) of each guess against its target [m].

        Raises:
            KinematicsError: a guess is at a straight knee or singular.
        """
        t = np.asarray(t, dtype=float)
        com, left, right = (np.asarray(a, dtype=float) for a in (com_pos, foot_left, foot_right))
        qg = np.asarray(q_guess, dtype=float)
        n = t.shape[0]
        targets, heading = _heading.heuristic_targets(
            com, left, right, checked_yaw(yaw, n), checked_pitch(pitch, n)
        )
        q6, sole, residual, fail, status = newton_series(
            targets, np.ascontiguousarray(qg[:, list(_FREE)]), self.max_step_rad,
            self.min_knee_rad, self.max_cond, self._hmap, self._tree,
        )  # fmt: skip
        if fail >= 0:
            raise failure(self._limits, f"t={t[fail]:.4f} s (sample {fail})", targets[fail], status)
        base_pos, base_quat = pelvis_pose(right, sole, heading)
        result = IKResult(t=t, q=_expand_rows(q6, targets), base_pos=base_pos,
                          base_quat=base_quat, iterations=np.ones(n, dtype=np.int64))  # fmt: skip
        return result, residual


def _vec3(name: str, value: ArrayLike) -> _FloatArray:
    a = np.asarray(value, dtype=float)
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise KinematicsError(f"{name}={a.tolist()} must be a finite 3-vector [m]")
    return a
