"""CoM-based inverse kinematics (paper Sec. II-C, equations (17)-(19)).

The heuristic (17) fixes the orientation of both feet to that of the pelvis (straight
walking on flat ground): both hip yaws and the waist are zero, ``q_hip_roll +
q_ankle_roll = 0`` and ``q_hip_pitch + q_knee + q_ankle_pitch = 0`` in each leg. The pelvis
then stays level (identity orientation) and six joint angles remain,

    Q = [q2 q3 q5 q8 q9 q11]
      = [right hip roll, right hip pitch, right ankle pitch,
         left hip roll, left hip pitch, left ankle pitch]  [rad],

which are found by Newton-Raphson so that

    P = [P_CR, P_LR]  [m]

matches its target (18): ``P_CR`` is the true multibody CoM relative to the right sole
center and ``P_LR`` the left sole center relative to the right sole center, both in world
axes. Left support targets ``P_CL, P_RL`` are converted with (19).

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
from ezr.robots.heuristic import HEURISTIC_MAP, expand_heuristic, reduce_heuristic
from ezr.robots.ik_kernel import (
    _FREE,
    _STATUS_OK,
    _STATUS_TEXT,
    _expand,
    _expand_rows,
    _newton_series,
    _residual_jacobian,
    _solve_sample,
    _solve_series,
    sample_settings,
)
from ezr.robots.ik_protocol import IKResult, level_quats
from ezr.robots.tree import KinematicTree, _kinematics, kinematic_tree

if TYPE_CHECKING:
    import mujoco

__all__ = [
    "HEURISTIC_MAP",
    "CoMIK",
    "IKResult",
    "KinematicTree",
    "expand_heuristic",
    "kinematic_tree",
    "level_quats",
    "reduce_heuristic",
]

_FloatArray = NDArray[np.float64]


class CoMIK:
    """CoM-based inverse kinematics of the MARI-3 model under the heuristic (17).

    Args:
        model: the MuJoCo model (``ezr.robots.model.load_model()`` when omitted): a floating
            pelvis (body 1, free joint first) followed by the 13 hinges of
            :data:`ezr.robots.model.JOINT_NAMES`, and sites ``right_sole`` and ``left_sole``.
        tol_m: convergence threshold on the largest residual component [m].
        max_iter: Newton-Raphson iterations allowed per sample.
        max_step_rad: largest joint change of one Newton step [rad] (step clipping).
        min_knee_rad: smallest knee flexion accepted; straighter knees are singular [rad].
        max_cond: largest accepted condition number of the (6, 6) Jacobian, in the
            1-norm ``‖J‖₁ ‖J⁻¹‖₁`` (within a factor of 6 of the 2-norm one, and cheap).
            These five are fixed at construction (the per-tick solve keeps a copy).
    """

    def __init__(
        self,
        model: mujoco.MjModel | None = None,
        *,
        tol_m: float = 1e-9,
        max_iter: int = 50,
        max_step_rad: float = 0.3,
        min_knee_rad: float = 0.05,
        max_cond: float = 1e4,
    ) -> None:
        import mujoco

        from ezr.robots.model import JOINT_NAMES, load_model

        if model is None:
            model = load_model(scene=False)
        self.model = model
        self.tol_m = float(tol_m)
        self.max_iter = int(max_iter)
        self.max_step_rad = float(max_step_rad)
        self.min_knee_rad = float(min_knee_rad)
        self.max_cond = float(max_cond)

        names = tuple(model.joint(i).name for i in range(1, model.njnt))
        if model.jnt_type[0] != mujoco.mjtJoint.mjJNT_FREE or names != JOINT_NAMES:
            raise KinematicsError(
                f"model joints are {names}: expected a free joint followed by {JOINT_NAMES}"
            )
        self._tree = kinematic_tree(model)
        self._hmap = np.ascontiguousarray(HEURISTIC_MAP)
        key = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, "stand")
        if key >= 0:
            self.q_stand = model.key_qpos[key, 7:].copy()
        else:
            self.q_stand = expand_heuristic([0.0, -0.4, -0.4, 0.0, -0.4, -0.4])
        self._sample = sample_settings(self.tol_m, self.max_iter, self.max_step_rad,
                                       self.min_knee_rad, self.max_cond, self._hmap)  # fmt: skip
        self._sample_target = self._sample["target"][0]
        self._tree_group = self._tree.group()

    # ---------------------------------------------------------------- kinematics
    def fk(self, q13: ArrayLike) -> tuple[_FloatArray, _FloatArray]:
        """Forward kinematics of ``P`` with the pelvis level (any 13 joint angles).

        Args:
            q13: (13,) joint angles in model joint order [rad].

        Returns:
            ``p_cr`` (3,): whole-body CoM relative to the right sole center [m] and
            ``p_lr`` (3,): left sole center relative to the right sole center [m], both
            in world axes.
        """
        q13 = np.asarray(q13, dtype=float)
        if q13.shape != (13,):
            raise KinematicsError(f"q13 has shape {q13.shape}: expected (13,)")
        com, sites, _, _ = _kinematics(q13, *self._tree, False)
        return com - sites[0], sites[1] - sites[0]

    def com_and_soles(self, q13: ArrayLike) -> tuple[_FloatArray, _FloatArray, _FloatArray]:
        """Whole-body CoM and sole centers in the pelvis frame (pelvis at the origin, level).

        Args:
            q13: (13,) joint angles in model joint order [rad].

        Returns:
            ``com`` (3,), ``right_sole`` (3,) and ``left_sole`` (3,) [m].
        """
        q13 = np.asarray(q13, dtype=float)
        if q13.shape != (13,):
            raise KinematicsError(f"q13 has shape {q13.shape}: expected (13,)")
        com, sites, _, _ = _kinematics(q13, *self._tree, False)
        return com, sites[0], sites[1]

    def jacobian(self, q6: ArrayLike) -> _FloatArray:
        """Analytic Jacobian dP/dQ of (18) at ``Q``.

        Args:
            q6: (6,) ``Q = [q2 q3 q5 q8 q9 q11]`` [rad].

        Returns:
            (6, 6) Jacobian [m/rad]; rows ``[P_CR, P_LR]``, columns ``Q``.
        """
        q6 = np.asarray(q6, dtype=float)
        if q6.shape != (6,):
            raise KinematicsError(f"q6 has shape {q6.shape}: expected (6,)")
        _, jac, _, _ = _residual_jacobian(q6, np.zeros(6), self._hmap, self._tree)
        return jac

    # ---------------------------------------------------------------- solving
    def _run(
        self,
        targets: _FloatArray,
        q6_start: _FloatArray,
        t: _FloatArray | None,
        predict: bool,
        guesses: _FloatArray | None = None,
    ) -> tuple[_FloatArray, NDArray[np.int64], _FloatArray]:
        guesses = np.zeros((0, 6)) if guesses is None else guesses
        q6, iters, sole, fail, status, err = _solve_series(
            targets, q6_start, guesses, self.tol_m, self.max_iter, self.max_step_rad,
            self.min_knee_rad, self.max_cond, predict, self._hmap, self._tree,
        )  # fmt: skip
        if fail >= 0:
            when = f"t={t[fail]:.4f} s (sample {fail})" if t is not None else "the single solve"
            raise self._failure(when, targets[fail], status, err)
        return q6, iters, sole

    def _failure(self, when: str, p: _FloatArray, status: int, err: float) -> KinematicsError:
        return KinematicsError(
            f"IK failed at {when}: target P_CR={np.round(p[:3], 6).tolist()} m, "
            f"P_LR={np.round(p[3:], 6).tolist()} m is unreachable or singular: "
            f"{_STATUS_TEXT[status]} (residual {err:.3g} m after {self.max_iter} "
            f"iterations at most; need knee >= {self.min_knee_rad} rad and Jacobian "
            f"condition <= {self.max_cond:g})"
        )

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
        target = np.concatenate([_vec3("p_cr", p_cr), _vec3("p_lr", p_lr)])
        q6, iters, _ = self._run(target[None, :], self._start(q0), None, False)
        return _expand(q6[0]), int(iters[0])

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

        Returns:
            The joint angles and the pelvis pose of every sample: MuJoCo's forward
            kinematics of ``IKResult.qpos`` reproduces ``com_pos``, ``foot_left`` and
            ``foot_right``.

        Raises:
            KinematicsError: a sample is unreachable or singular (the message names its
                time and target).
        """
        t = np.asarray(t, dtype=float)
        if t.ndim != 1:
            raise KinematicsError(f"t has shape {t.shape}: expected (N,)")
        n = t.shape[0]
        arrays = []
        for name, value in (("com_pos", com_pos), ("foot_left", foot_left),
                            ("foot_right", foot_right)):  # fmt: skip
            a = np.asarray(value, dtype=float)
            if a.shape != (n, 3):
                raise KinematicsError(f"{name} has shape {a.shape}: expected ({n}, 3)")
            if not np.all(np.isfinite(a)):
                raise KinematicsError(f"{name} contains non-finite values")
            arrays.append(a)
        com, left, right = arrays
        targets = np.ascontiguousarray(np.hstack([com - right, left - right]))
        guesses = None
        if q_guess is not None:
            qg = np.asarray(q_guess, dtype=float)
            if qg.shape != (n, 13):
                raise KinematicsError(f"q_guess has shape {qg.shape}: expected ({n}, 13)")
            guesses = np.ascontiguousarray(qg[:, list(_FREE)])
        q6, iters, sole = self._run(targets, self._start(q0), t, True, guesses)
        return IKResult(t=t, q=_expand_rows(q6), base_pos=right - sole,
                        base_quat=level_quats(n), iterations=iters)  # fmt: skip

    def solve_sample(
        self,
        com: _FloatArray,
        foot_left: _FloatArray,
        foot_right: _FloatArray,
        q_guess: _FloatArray,
        base_guess: _FloatArray | None = None,
    ) -> tuple[_FloatArray, _FloatArray]:
        """One sample solved from a guess, for online use (no argument checks).

        Args:
            com: (3,) CoM target, world [m].
            foot_left: (3,) left sole center [m].
            foot_right: (3,) right sole center [m].
            q_guess: (13,) joint angles to start from [rad].
            base_guess: unused (the pelvis follows from the right sole).

        Returns:
            The joint angles (13,) [rad] and the pelvis position (3,) [m].

        Raises:
            KinematicsError: the target is unreachable or singular.
        """
        q, base, status, err = _solve_sample(
            com, foot_left, foot_right, q_guess, self._sample, self._tree_group
        )
        if status != _STATUS_OK:
            raise self._failure("the single solve", self._sample_target[0], status, err)
        return q, base

    def newton_step(
        self,
        t: ArrayLike,
        com_pos: ArrayLike,
        foot_left: ArrayLike,
        foot_right: ArrayLike,
        q_guess: ArrayLike,
        base_guess: ArrayLike | None = None,
    ) -> tuple[IKResult, _FloatArray]:
        """One Newton-Raphson step per sample from a nearby joint motion.

        For iterations in which the targets move a little from pass to pass (the
        ``multibody`` planning iteration): the error after the step is of second order in
        the guess's residual, which is returned, so a step from a guess whose residual is
        ``r`` leaves an error of about ``r² / 0.1 m``. The guesses are checked like
        :meth:`solve_pattern`'s solutions (knee flexion, Jacobian condition).

        Args:
            t: (N,) sample times [s] (for the error message).
            com_pos: (N, 3) whole-body CoM targets in the world frame [m].
            foot_left: (N, 3) left sole centers [m].
            foot_right: (N, 3) right sole centers [m].
            q_guess: (N, 13) joint motion to step from [rad].
            base_guess: its pelvis positions; not needed here (the pelvis follows from
                the right sole), accepted for the interface of the generic leg IK.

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
        targets = np.ascontiguousarray(np.hstack([com - right, left - right]))
        q6, sole, residual, fail, status = _newton_series(
            targets, np.ascontiguousarray(qg[:, list(_FREE)]), self.max_step_rad,
            self.min_knee_rad, self.max_cond, self._hmap, self._tree,
        )  # fmt: skip
        if fail >= 0:
            p = targets[fail]
            raise KinematicsError(
                f"IK failed at t={t[fail]:.4f} s (sample {fail}): target "
                f"P_CR={np.round(p[:3], 6).tolist()} m, P_LR={np.round(p[3:], 6).tolist()} m "
                f"is unreachable or singular: {_STATUS_TEXT[status]} (need knee >= "
                f"{self.min_knee_rad} rad and Jacobian condition <= {self.max_cond:g})"
            )
        result = IKResult(
            t=t, q=_expand_rows(q6), base_pos=right - sole, base_quat=level_quats(n),
            iterations=np.ones(n, dtype=np.int64),
        )  # fmt: skip
        return result, residual


def _vec3(name: str, value: ArrayLike) -> _FloatArray:
    a = np.asarray(value, dtype=float)
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise KinematicsError(f"{name}={a.tolist()} must be a finite 3-vector [m]")
    return a
