"""CoM-based IK for any biped with two 6-DOF legs, by Newton-Raphson on MuJoCo's Jacobians.

For a robot without the MARI-3 heuristic (17): the pelvis stays upright and faces +x
(or turns by its yaw ψ), the upper-body joints hold their standing angles, and the
fifteen unknowns

    x = [pelvis position (3), right leg (6), left leg (6)]

solve the fifteen equations

    CoM(x) = CoM target (3),   sole pose(x) = sole target, level, at its yaw (6 per foot),

the CoM being the true multibody CoM. They are solved in the pelvis heading frame
(:mod:`ezr.robots.heading`): the targets turned by ``R_z(ψ)ᵀ``, each sole's target
orientation ``R_target = R_z(sole yaw − ψ)``, the pelvis position turned back into the
world. The Jacobian is exact (the subtree-CoM and site Jacobians restricted to the free
joint's translation and the twelve leg joints); the orientation residual of a sole is
the rotation vector of ``R_target^T R``, whose Jacobian is ``R_target^T`` times the
site's rotational Jacobian to first order (Newton then still converges quadratically, as
the error vanishes).

The residual and Jacobian are compiled (:mod:`ezr.robots.leg_ik_kernel`, on the
kinematic tree of :mod:`ezr.robots.tree`); :meth:`LegIK._residual` computes the same
with MuJoCo's own kinematics and Jacobians, and a test checks that they agree. It needs
nothing of the robot beyond the joint names of its legs and its sole sites.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ezr.errors import KinematicsError
from ezr.planning.frames import rotation_vector
from ezr.robots.heading import Heading, checked_pitch, checked_yaw, pelvis_quats
from ezr.robots.ik import CoMIK
from ezr.robots.ik_protocol import IKResult, IKSeries, InverseKinematics
from ezr.robots.ik_series import legik_series
from ezr.robots.leg_ik_kernel import turn_z, turned_sample
from ezr.robots.leg_ik_solve import solve_series, step_series
from ezr.robots.lumped import legs_only
from ezr.robots.tree import kinematic_tree

if TYPE_CHECKING:
    import mujoco

    from ezr.robots.registry import Robot

__all__ = ["LegIK", "make_ik"]

_FloatArray = NDArray[np.float64]


def _rotation_matrix(vec: _FloatArray) -> _FloatArray:
    """(3, 3) rotation matrix of a rotation vector (3,) [rad] (Rodrigues)."""
    angle = np.linalg.norm(vec)
    if angle == 0.0:
        return np.eye(3)
    k = vec / angle
    skew = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + np.sin(angle) * skew + (1.0 - np.cos(angle)) * skew @ skew


class LegIK:
    """CoM-based IK of a biped with 6-DOF legs (see the module docstring).

    Args:
        model: the robot's MuJoCo model (a free joint first).
        robot: its registry entry (leg joints, sole sites, standing keyframe).
        tol_m: convergence threshold on the largest residual component [m, rad].
        max_iter: Newton-Raphson iterations allowed per sample.
        damped_iter: Levenberg-Marquardt iterations of the planning solves' fallback for a
            sample Newton-Raphson does not solve (a straight knee, where the Jacobian loses
            rank, or a target out of reach; the online :meth:`solve_sample` has none).
        max_step: largest change of one Newton step [m or rad].
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        robot: Robot,
        *,
        tol_m: float = 1e-10,
        max_iter: int = 30,
        damped_iter: int = 200,
        max_step: float = 0.2,
    ) -> None:
        import mujoco

        self.model = model
        self.data = mujoco.MjData(model)
        self.robot = robot
        self.tol_m, self.max_iter, self.max_step = float(tol_m), int(max_iter), float(max_step)
        self.damped_iter = int(damped_iter)
        key = model.key(robot.stand_key).id
        self.q_stand = model.key_qpos[key].copy()
        names = list(robot.joint_names)
        self.joint_qadr = np.array([model.jnt_qposadr[model.joint(n).id] for n in names])
        legs = [*robot.leg_joints["right"], *robot.leg_joints["left"]]
        self.leg_qadr = np.array([model.jnt_qposadr[model.joint(n).id] for n in legs])
        leg_dof = [model.jnt_dofadr[model.joint(n).id] for n in legs]
        self.dofs = np.array([0, 1, 2, *leg_dof])  # free-joint translation, then the legs
        self.sites = [model.site(robot.sole_sites[side]).id for side in ("right", "left")]
        self._jp = np.zeros((3, model.nv))
        self._jr = np.zeros((3, model.nv))
        # The compiled kernel works on the hinges in model order (qpos after the free joint).
        hinges = [model.joint(i).name for i in range(1, model.njnt)]
        self._joint_col = np.array([hinges.index(n) for n in names])
        self._legs = np.array([hinges.index(n) for n in legs], dtype=np.int64)
        # Only the legs move: the rest of the body rides on the pelvis, one lumped mass.
        self._tree = legs_only(kinematic_tree(model), self.q_stand[7:])[0]
        self._tree_group = self._tree.group()
        site_quat = model.site_quat[self.sites]
        if not np.allclose(site_quat, [1.0, 0.0, 0.0, 0.0]):
            raise KinematicsError("the sole sites must be aligned with their bodies (quat 1 0 0 0)")
        self.data.qpos[:] = self.q_stand
        mujoco.mj_kinematics(model, self.data)
        mujoco.mj_comPos(model, self.data)
        self._com_stand = self.data.subtree_com[0].copy()
        self._no_guess_p = np.zeros((0, 3))
        self._no_guess_q = np.zeros((0, model.njnt - 1))

    def _residual(
        self, qpos: _FloatArray, target: _FloatArray, want_jac: bool
    ) -> tuple[_FloatArray, _FloatArray]:
        """Residual and Jacobian by MuJoCo (the reference the compiled kernel is tested on)."""
        import mujoco

        m, d = self.model, self.data
        d.qpos[:] = qpos
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        res = np.empty(15)
        res[0:3] = d.subtree_com[0] - target[0:3]
        jac = np.zeros((15, 15))
        if want_jac:
            mujoco.mj_jacSubtreeCom(m, d, self._jp, 0)
            jac[0:3] = self._jp[:, self.dofs]
        for k, site in enumerate(self.sites):
            row = 3 + 6 * k
            rot_t = _rotation_matrix(target[row + 3 : row + 6])  # the sole's target
            res[row : row + 3] = d.site_xpos[site] - target[row : row + 3]
            res[row + 3 : row + 6] = rotation_vector(rot_t.T @ d.site_xmat[site].reshape(3, 3))
            if want_jac:
                mujoco.mj_jacSite(m, d, self._jp, self._jr, site)
                jac[row : row + 3] = self._jp[:, self.dofs]
                jac[row + 3 : row + 6] = rot_t.T @ self._jr[:, self.dofs]
        return res, jac

    def _targets(
        self,
        com_pos: ArrayLike,
        foot_left: ArrayLike,
        foot_right: ArrayLike,
        yaw: _FloatArray | None = None,
        pitch: _FloatArray | None = None,
    ) -> tuple[_FloatArray, Heading | None]:
        """The kernel's targets (N, 15) in the pelvis heading frame, and that heading.

        From world targets (N, 3) each [m], ``yaw`` (N, 3) (pelvis, left, right) and
        ``pitch`` (N, 2) (left, right) [rad]: each sole's orientation is
        ``R_z(sole yaw − ψ) R_y(pitch)``, as a rotation vector.
        """
        com, left, right = (np.asarray(a, dtype=float) for a in (com_pos, foot_left, foot_right))
        n = com.shape[0]
        targets = np.zeros((n, 15))
        targets[:, 0:3] = com
        targets[:, 3:6] = right
        targets[:, 9:12] = left
        heading = None if yaw is None else Heading(yaw[:, 0])
        if heading is not None:
            for col in (0, 3, 9):
                targets[:, col : col + 3] = heading.to_local(targets[:, col : col + 3])
        for col, side in ((6, 2), (12, 1)):
            turn = np.zeros(n) if heading is None or yaw is None else heading.relative(yaw[:, side])
            if pitch is None:
                targets[:, col + 2] = turn  # rotation vectors (0, 0, sole yaw - ψ)
            else:
                from scipy.spatial.transform import Rotation  # 0.1 s to import: pitched soles only

                euler = np.column_stack([turn, pitch[:, side - 1]])
                targets[:, col : col + 3] = Rotation.from_euler("ZY", euler).as_rotvec()
        return targets, heading

    def solve_pattern(
        self,
        t: ArrayLike,
        com_pos: ArrayLike,
        foot_left: ArrayLike,
        foot_right: ArrayLike,
        q_guess: ArrayLike | None = None,
        *,
        yaw: ArrayLike | None = None,
        pitch: ArrayLike | None = None,
    ) -> IKResult:
        """Joint motion of a whole pattern, each sample from the previous (or its guess).

        Arguments and result as :meth:`ezr.robots.ik.CoMIK.solve_pattern`.

        Raises:
            KinematicsError: a sample does not converge (out of reach or singular).
        """
        t = np.asarray(t, dtype=float)
        n = t.shape[0]
        targets, heading = self._targets(
            com_pos, foot_left, foot_right, checked_yaw(yaw, n), checked_pitch(pitch, n)
        )
        p0 = self._pelvis_under(targets[0, 0:3])
        q0 = self.q_stand[7:].copy()
        if q_guess is None:
            gp, gq = self._no_guess_p, self._no_guess_q
        else:
            gq = np.zeros((n, q0.shape[0]))
            gq[:] = q0
            gq[:, self._joint_col] = np.asarray(q_guess, dtype=float)
            gp = self._pelvis_under(targets[:, 0:3])
        p, q, iters = self._solve(targets, p0, q0, gp, gq, t)
        return self._assemble(t, p, q, iters, heading)

    def series(
        self, t: ArrayLike, com_pos: ArrayLike, foot_left: ArrayLike, foot_right: ArrayLike,
        *, yaw: ArrayLike | None = None, pitch: ArrayLike | None = None,
    ) -> IKSeries:  # fmt: skip
        """:meth:`solve_pattern` a stretch at a time (:mod:`ezr.robots.ik_series`)."""
        return legik_series(self, t, com_pos, foot_left, foot_right, yaw, pitch)

    def _pelvis_under(self, com: _FloatArray) -> _FloatArray:
        """The standing posture's pelvis position(s) moved under CoM target(s) [m]."""
        return self.q_stand[0:3] + com - self._com_stand

    def _solve(
        self,
        targets: _FloatArray,
        p0: _FloatArray,
        q0: _FloatArray,
        gp: _FloatArray,
        gq: _FloatArray,
        t: _FloatArray | None,
    ) -> tuple[_FloatArray, _FloatArray, NDArray[np.int64]]:
        """The compiled series solve, its failures as :class:`KinematicsError`.

        Planning solves (``t`` given) fall back on Levenberg-Marquardt; the online one not.
        """
        damped = 0 if t is None else self.damped_iter
        p, q, iters, fail, err = solve_series(
            targets, p0, q0, gp, gq, self._legs, self.tol_m, self.max_iter, damped,
            self.max_step, self._tree_group,
        )  # fmt: skip
        if fail >= 0:
            when = f"t={t[fail]:.4f} s (sample {fail})" if t is not None else "the single solve"
            tried = f"Newton-Raphson ({self.max_iter} iterations)"
            if damped:
                tried += f" and Levenberg-Marquardt ({damped})"
            raise KinematicsError(
                f"IK failed at {when}: {tried} leave a residual of {err:.3g} [m, rad] "
                "(the target is out of the legs' reach)"
            )
        return p, q, iters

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
        """One sample solved from a guess, for online use (as CoMIK's).

        ``q_guess`` is in the robot's joint order; ``base_guess`` the pelvis position to
        start from (world; the standing one under the CoM when omitted); ``yaw`` (3,) the
        pelvis, left sole and right sole yaw [rad]; ``pitch`` (2,) the left and right soles'
        pitch [rad]. Returns the joint angles and the
        pelvis position (world).

        Raises:
            KinematicsError: the target is unreachable or singular.
        """
        if pitch is not None:  # a pitched sole: the general targets of one sample
            turned = None if yaw is None else yaw[None, :]
            targets, _ = self._targets(com[None, :], foot_left[None, :], foot_right[None, :],
                                       turned, pitch[None, :])  # fmt: skip
            cos, sin = (1.0, 0.0) if yaw is None else (math.cos(yaw[0]), math.sin(yaw[0]))
        elif yaw is None:
            targets, _ = self._targets(com[None, :], foot_left[None, :], foot_right[None, :])
            cos, sin = 1.0, 0.0
        else:
            targets = turned_sample(com, foot_left, foot_right, yaw)
            cos, sin = math.cos(yaw[0]), math.sin(yaw[0])
        q0 = self.q_stand[7:].copy()
        q0[self._joint_col] = q_guess
        if base_guess is None:
            p0 = self._pelvis_under(targets[0, 0:3])
        else:
            p0 = base_guess if yaw is None else turn_z(base_guess, cos, -sin)
        p, q, _ = self._solve(targets, p0, q0, self._no_guess_p, self._no_guess_q, None)
        base = p[0] if yaw is None else turn_z(p[0], cos, sin)
        return q[0, self._joint_col], base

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
        """One Newton step per sample from a nearby joint motion (as CoMIK's).

        ``base_guess`` (N, 3) is the pelvis position of that motion, world (by default
        the stand posture's pelvis under the CoM targets); ``yaw`` (N, 3) as in
        :meth:`solve_pattern`.
        """
        t = np.asarray(t, dtype=float)
        n = t.shape[0]
        targets, heading = self._targets(
            com_pos, foot_left, foot_right, checked_yaw(yaw, n), checked_pitch(pitch, n)
        )
        gq = np.tile(self.q_stand[7:], (n, 1))
        gq[:, self._joint_col] = np.asarray(q_guess, dtype=float)
        if base_guess is None:
            gp = self._pelvis_under(targets[:, 0:3])
        else:
            gp = np.array(base_guess, dtype=float)
            gp = gp if heading is None else heading.to_local(gp)
        try:
            p, q, residual = step_series(targets, gp, gq, self._legs, self.max_step, self._tree)
        except np.linalg.LinAlgError:
            raise KinematicsError("the leg Jacobian is singular, even damped") from None
        return self._assemble(t, p, q, np.ones(n, dtype=np.int64), heading), residual

    def _assemble(
        self,
        t: _FloatArray,
        p: _FloatArray,
        q: _FloatArray,
        iters: NDArray[np.int64],
        heading: Heading | None,
    ) -> IKResult:
        """The result in world axes from the solve's (pelvis ``p`` in the heading frame)."""
        base_pos = p if heading is None else heading.to_world(p)
        return IKResult(
            t=t, q=q[:, self._joint_col], base_pos=base_pos,
            base_quat=pelvis_quats(heading, t.shape[0]), iterations=iters,
        )  # fmt: skip


def make_ik(model: mujoco.MjModel, robot: str) -> InverseKinematics:
    """The CoM-based IK of a packaged robot: the paper's heuristic or the generic one."""
    from ezr.robots.registry import get_robot

    entry = get_robot(robot)
    if entry.ik == "heuristic17":
        return CoMIK(model)
    return LegIK(model, entry)
