"""Multibody-consistent EZR: the whole robot's IAMR in the ZMP equations, iterated.

The one-body IAMR of the paper (Euler's equations of a rigid body about the CoM) is a
tenth of the angular momentum rate a biped really has: the swing leg lifting and
swinging dominates it. The ``multibody`` IAMR mode puts the true one into the ZMP
equations (13) as an input, ``L̇ = L̇_robot(t)``, and finds it by a fixed-point iteration
on the L̇ series of the whole walk:

1. plan with the input ``u_k`` (pass 1: ``u_1 = 0``, the 3-D LIPM);
2. solve the CoM-based IK of the planned CoM and feet (warm-started from the previous
   pass's joint motion, which is close);
3. evaluate the robot's centroidal ``L̇`` along that joint motion
   (:class:`ezr.robots.centroidal.Centroidal`, which agrees with MuJoCo's inverse dynamics);
4. stop when ``max |L̇ − u_k| / (m g)``, the ZMP shift the mismatch causes, is at most
   ``multibody_tol_m``; otherwise ``u_{k+1} = L̇`` (a full step; the map is a contraction
   with a factor of about 0.2 on the default walk, because the legs' momentum depends
   only weakly on where the CoM goes) and go back to 1.

Because the IK reproduces the planned CoM exactly, the converged pattern's multibody ZMP
equals its ``zmp_ref`` up to ``multibody_tol_m`` and the finite differences of the
motion. In double support the CoM polynomial is not changed; the pattern's ``zmp_ref``
there is the ZMP of that polynomial with the robot's L̇ (see :func:`ezr.planning.planner.plan`),
whose margin inside the two-foot support polygon the multibody check reports.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ezr.errors import ConvergenceError, KinematicsError
from ezr.params import Config, PlannerParams
from ezr.pattern import SUPPORT_DOUBLE, Pattern

if TYPE_CHECKING:
    import mujoco

    from ezr.planning.layout import Layout
    from ezr.robots.centroidal import Centroidal
    from ezr.robots.ik import IKResult

__all__ = ["MultibodyPlan", "plan_multibody"]

_NO_ZMP = ("the planned motion needs the floor to pull (no ZMP); the gait is too fast for "
           "the robot (lower stride_m or foot_height_m, or lengthen single_support_s or "
           "swing_rise_s)")  # fmt: skip

#: A pass's IK takes Newton steps from the last pass's joint motion until the residual
#: of the guess is at most this [m] (the step's error is of second order in it) …
_ONE_STEP_M = 1e-3
#: … but at most this many.
_MAX_STEPS = 4
#: The final joint motion is one Newton step from a guess within this residual [m]:
#: the step's error is about 2.9 r² / m (measured), below the IK tolerance of 1e-9 m.
_VERIFIED_M = 1.5e-5


@dataclass(frozen=True)
class MultibodyPlan:
    """The outcome of the ``multibody`` iteration.

    Attributes:
        pattern: the consistent pattern, with its joint motion (``q``, pelvis pose); its
            ``iamr`` is the robot's L̇ it was planned with, and ``meta["multibody"]``
            records the iteration.
        passes: one dict per pass: ``pass``, ``iamr_change_m`` (``max |L̇ − u| / (m g)``
            [m]), and the multibody ZMP error against ``zmp_ref`` in single support (both
            over the samples judged, :func:`plan_multibody`'s ``judged``) by the
            compiled centroidal dynamics: ``rms_x_m``, ``rms_y_m``, ``max_x_m``,
            ``max_y_m`` [m], and ``ik_iterations`` (mean Newton iterations per sample).
    """

    pattern: Pattern
    passes: list[dict[str, Any]] = field(default_factory=list)


def _stats(err: NDArray[np.float64]) -> dict[str, float]:
    rms = np.sqrt(np.mean(err**2, axis=0))
    peak = np.max(np.abs(err), axis=0)
    return {
        "rms_x_m": float(rms[0]),
        "rms_y_m": float(rms[1]),
        "max_x_m": float(peak[0]),
        "max_y_m": float(peak[1]),
    }


class _Anderson:
    """Anderson acceleration (type II) of a fixed-point map ``u ↦ G(u)`` on a flat vector.

    With ``depth`` 0 it is the plain fixed point ``u_{k+1} = G(u_k)``.
    """

    def __init__(self, depth: int) -> None:
        self.depth = depth
        self._g: list[NDArray[np.float64]] = []
        self._f: list[NDArray[np.float64]] = []

    def __call__(self, u: NDArray[np.float64], g: NDArray[np.float64]) -> NDArray[np.float64]:
        self._g.append(g.ravel().copy())
        self._f.append((g - u).ravel())
        self._g = self._g[-(self.depth + 1) :]
        self._f = self._f[-(self.depth + 1) :]
        if self.depth == 0 or len(self._f) < 2:
            return g.copy()
        d_f = np.column_stack([b - a for a, b in zip(self._f[:-1], self._f[1:], strict=True)])
        d_g = np.column_stack([b - a for a, b in zip(self._g[:-1], self._g[1:], strict=True)])
        gamma, *_ = np.linalg.lstsq(d_f, self._f[-1], rcond=None)
        return (self._g[-1] - d_g @ gamma).reshape(g.shape)


def plan_multibody(
    config: Config,
    model: mujoco.MjModel | None = None,
    layout: Layout | None = None,
    iamr_start: NDArray[np.float64] | None = None,
    judged: int | None = None,
) -> MultibodyPlan:
    """Plan a walk whose own multibody ZMP is its reference (``multibody`` IAMR mode).

    Pass 1 solves the IK of the whole walk; later passes take Newton steps per sample
    from the previous pass's joint motion (the targets move little: one step, two in the
    first passes, whose error is of second order and which the next pass corrects). Once
    the IAMR change is within tolerance on a motion whose last step started within 15 µm of
    its targets (so that the step left less than 1e-9 m, the IK tolerance; one more step
    is taken and the change measured again if not), the iteration ends.

    Args:
        config: the parameters; its IAMR mode is taken as ``multibody`` whatever it says.
            ``[planner] multibody_tol_m``, ``multibody_max_iter`` and
            ``multibody_anderson_depth`` control the iteration.
        model: the robot's MuJoCo model (the packaged MARI-3 model when omitted).
        layout: the walk's footsteps and timing (default: the config's ``walk_layout``).
        iamr_start: (N, 2) the first pass's IAMR input [N·m] (default zero, the LIPM): a
            nearby plan's L̇, as a replan has it from the plan it replaces.
        judged: the change is judged over the walk's first ``judged`` samples only (all
            by default): a replan that keeps only those (:mod:`ezr.control.replan`).

    Returns:
        The consistent pattern, with joints, and the record of every pass.

    Raises:
        ConvergenceError: the iteration did not reach ``multibody_tol_m`` within
            ``multibody_max_iter`` passes (or diverged); the message gives the last
            change and the parameters to change.
        KinematicsError: a planned sample is out of the legs' reach.
    """
    from ezr.planning.planner import plan, walk_layout
    from ezr.robots.centroidal import Centroidal
    from ezr.robots.leg_ik import LegIK, make_ik
    from ezr.robots.model import load_model
    from ezr.robots.registry import get_robot

    config = config.replace(planner={"iamr_mode": "multibody"})
    planner = config.planner
    model = load_model(robot=config.robot.name) if model is None else model
    ik = make_ik(model, config.robot.name)
    dynamics = Centroidal(model, frozen=ik.q_stand[7:] if isinstance(ik, LegIK) else None)
    weight = config.robot.mass_kg * planner.gravity_mps2
    update = _Anderson(planner.multibody_anderson_depth)
    layout = walk_layout(config) if layout is None else layout
    n = layout.timeline.samples()
    u = np.zeros((n, 2)) if iamr_start is None else np.array(iamr_start, dtype=float)
    if u.shape != (n, 2):
        raise ValueError(f"iamr_start has shape {u.shape}: expected ({n}, 2)")
    rows = slice(0, n if judged is None else judged)
    motion: IKResult | None = None
    passes: list[dict[str, Any]] = []

    for k in range(1, planner.multibody_max_iter + 1):
        pattern = plan(config, iamr_input=u, layout=layout)
        try:
            motion, centroidal, change, exact = _solve_pass(
                ik, dynamics, pattern, motion, u, weight, planner.multibody_tol_m, rows
            )
        except KinematicsError as exc:
            raise KinematicsError(
                f"{config.reach_hint()}, in pass {k} of the multibody iteration: {exc}"
            ) from exc
        if not np.all(np.isfinite(centroidal.zmp)):
            raise ConvergenceError(f"multibody iteration, pass {k}: {_NO_ZMP}")
        single = pattern.support[rows] != SUPPORT_DOUBLE
        error = centroidal.zmp[rows][single] - pattern.zmp_ref[rows][single]
        passes.append({"pass": k, "iamr_change_m": change, **_stats(error)})
        if exact and change <= planner.multibody_tol_m:
            names = get_robot(config.robot.name).joint_names
            return MultibodyPlan(_converged(pattern, motion, names, passes, planner), passes)
        if k >= 3 and change > passes[-2]["iamr_change_m"] > passes[-3]["iamr_change_m"]:
            break  # growing twice in a row: diverging
        u = update(u, centroidal.angmom_rate[:, :2])
    raise _not_converged(passes, planner)


def _not_converged(passes: list[dict[str, Any]], planner: PlannerParams) -> ConvergenceError:
    """The error of an iteration that did not converge, with its change per pass."""
    history = ", ".join(f"{p['iamr_change_m'] * 1e3:.3g}" for p in passes)
    return ConvergenceError(
        f"multibody iteration did not converge: after {len(passes)} passes the IAMR still "
        f"changes by {passes[-1]['iamr_change_m'] * 1e3:.3g} mm of ZMP > multibody_tol_m="
        f"{planner.multibody_tol_m} m (change per pass [mm]: {history}); raise "
        "multibody_max_iter or multibody_tol_m, or make the gait gentler (stride_m, "
        "single_support_s, foot_height_m)"
    )


def _solve_pass(
    ik: Any,
    dynamics: Centroidal,
    pattern: Pattern,
    motion: IKResult | None,
    u: NDArray[np.float64],
    weight: float,
    tol_m: float,
    rows: slice,
) -> tuple[IKResult, Any, float, bool]:
    """One pass's joint motion and the robot's centroidal dynamics along it.

    Args:
        ik: the robot's CoM-based IK.
        dynamics: the robot's centroidal dynamics.
        pattern: the pass's plan.
        motion: the previous pass's joint motion (None in the first pass: solved cold).
        u: (N, 2) the IAMR input the pass was planned with [N·m].
        weight: the robot's weight m g [N].
        tol_m: ``multibody_tol_m`` [m].
        rows: the samples whose change is judged.

    Returns:
        The joint motion, its centroidal dynamics, the change ``max |L̇ − u| / (m g)``
        [m], and whether the motion is exact (solved cold, or stepped from within
        :data:`_VERIFIED_M`).
    """
    targets = (pattern.t, pattern.com_pos, pattern.foot_left, pattern.foot_right)
    orient = {"yaw": pattern.yaw, "pitch": pattern.pitch}
    if motion is None:
        motion, exact = ik.solve_pattern(*targets, yaw=pattern.yaw, pitch=pattern.pitch), True
    else:
        # Newton steps from the last pass's joint motion until the targets have moved
        # less than _ONE_STEP_M from it; then the motion is within ~10 µm.
        for _ in range(_MAX_STEPS):
            motion, residual = ik.newton_step(*targets, motion.q, motion.base_pos, **orient)
            if residual.max() <= _ONE_STEP_M:
                break
        exact = bool(residual.max() <= _VERIFIED_M)
    assert motion is not None
    for _ in range(2):
        centroidal = dynamics.evaluate(pattern.t, motion.qpos)
        change = float(np.max(np.abs(centroidal.angmom_rate[rows, :2] - u[rows])) / weight)
        if exact or change > tol_m:
            break
        # Within tolerance but stepped from too far: one more step, whose guess is now
        # within _VERIFIED_M, and measure the change again on that motion.
        motion, residual = ik.newton_step(*targets, motion.q, motion.base_pos, **orient)
        exact = bool(residual.max() <= _VERIFIED_M)
    return motion, centroidal, change, exact


def _converged(
    pattern: Pattern,
    motion: IKResult,
    names: tuple[str, ...],
    passes: list[dict[str, Any]],
    planner: PlannerParams,
) -> Pattern:
    """The last pass's pattern with its joint motion and the record of the iteration."""
    meta = dict(pattern.meta)
    meta["multibody"] = {
        "converged": True,
        "passes": len(passes),
        "tol_m": planner.multibody_tol_m,
        "max_iter": planner.multibody_max_iter,
        "anderson_depth": planner.multibody_anderson_depth,
        "history": passes,
    }
    pattern = pattern.with_joints(motion.q, names, motion.base_pos, motion.base_quat)
    pattern.meta = meta
    return pattern
