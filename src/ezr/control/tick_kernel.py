"""The stabilizer's compiled steps of one tick, in two calls from Python.

Each call of a compiled kernel from Python costs its arguments' type resolution (an
integer ~0.2 µs, an array ~0.03 µs, a record array ~0.25 µs). :func:`adjust_and_feedback`
runs the footstep adjustment and the DCM feedback (:func:`~ezr.control.step_kernel.step_adjust`,
:func:`~ezr.control.feedback_kernel.feedback`) in one call, :func:`damp_feet` the foot
damping (:func:`~ezr.control.feedback_kernel.foot_damping`) after the online IK; both
read the estimate as its record (:data:`~ezr.control.estimator_groups.ESTIMATE_DTYPE`).
"""

from __future__ import annotations

import numba
import numpy as np
from numpy.typing import NDArray

from ezr.control.feedback_kernel import feedback, foot_damping
from ezr.control.step_kernel import step_adjust

__all__ = ["adjust_and_feedback", "damp_feet"]

_FloatArray = NDArray[np.float64]
_Group = NDArray[np.void]


@numba.njit(cache=True)
def adjust_and_feedback(
    k: int,
    support: int,
    est_group: _Group,
    plan: _Group,
    timing: _FloatArray,
    shrunk: _FloatArray,
    step_gains: _Group,
    step_state: _FloatArray,
    shifted: _Group,
    feedback_gains: _Group,
    clearance: _FloatArray,
    state: _FloatArray,
    desired: _FloatArray,
    com_cmd: _FloatArray,
    soles: _FloatArray,
) -> None:  # pragma: no cover - compiled
    """Steps 2-5 of :mod:`ezr.control.dcm` at tick ``k``: footstep adjustment, feedback.

    Args:
        k: the control tick.
        support: its support code (0 double, 1 left, 2 right).
        est_group: (1,) the estimate (``ESTIMATE_DTYPE``).
        plan: (K,) the plan table (:meth:`~ezr.control.plan_arrays.PlanArrays.table`).
        timing: (K, 4) the phase timing table (``step_kernel.P_*`` columns).
        shrunk: (2,) the soles' half length and width, shrunk [m].
        step_gains: (1,) the footstep adjustment's gains
            (:meth:`~ezr.control.step_kernel.StepGains.group`); none is made when its
            ``max_step_m`` is 0.
        step_state: (T_SIZE,) its state, updated.
        shifted: (K,) the plan as the adjustments shifted it; row ``k`` written.
        feedback_gains: (1,) the feedback's gains
            (:meth:`~ezr.control.feedback_kernel.FeedbackGains.group`).
        clearance: (K,) the landing clearance per tick [m].
        state: (S_SIZE,) the feedback's state, updated.
        desired: (2,) out: the corrected ZMP, world [m].
        com_cmd: (3,) out: the commanded CoM, world [m].
        soles: (2, 3) out: the commanded sole centers, left and right, world [m].
    """
    e = est_group[0]
    if step_gains[0].max_step_m > 0.0:
        step_adjust(k, support, e.dcm, e.sole, plan, timing, shrunk, step_gains, step_state,
                    shifted)  # fmt: skip
    feedback(k, support, e.dcm, e.com, e.sole, e.sole_yaw, e.normal_force, shifted, shrunk,
             feedback_gains, clearance, state, desired, com_cmd, soles)  # fmt: skip


@numba.njit(cache=True)
def damp_feet(
    k: int,
    support: int,
    est_group: _Group,
    desired: _FloatArray,
    zmp_ref: _FloatArray,
    shrunk: _FloatArray,
    gains: _Group,
    ankle: _FloatArray,
    ankle_col: NDArray[np.int64],
    ctrl: _FloatArray,
    torque: _FloatArray,
) -> None:  # pragma: no cover - compiled
    """Step 7 of :mod:`ezr.control.dcm`: foot damping into ``ctrl`` (nj,) [rad].

    Args:
        k: the control tick.
        support: its support code (0 double, 1 left, 2 right).
        est_group: (1,) the estimate (``ESTIMATE_DTYPE``; its ``contact`` flags).
        desired: (2,) the corrected ZMP, world [m].
        zmp_ref: (K, 2) the (shifted) plan's ZMP, world [m].
        shrunk: (2,) the soles' half length and width, shrunk [m].
        gains: (1,) foot damping's gains
            (:meth:`~ezr.control.feedback_kernel.DampingGains.group`).
        ankle: (2, 2) per foot its rotation offset about world x, y, updated [rad].
        ankle_col: (4,) the ankle (roll, pitch) joints' columns in ``ctrl``, left first.
        ctrl: (nj,) the joint targets, offsets added [rad].
        torque: (2, 2) out: the measured ankle torques (NaN without foot damping) [N·m].
    """
    e = est_group[0]
    foot_damping(k, support, e.contact, e.normal_force, e.foot_cop, e.sole, e.sole_yaw,
                 e.ankle_axes, e.sole_tilt, desired, zmp_ref, shrunk, gains, ankle, ankle_col,
                 ctrl, torque)  # fmt: skip
