"""Step timing: a single support held longer when its next step cannot catch the DCM.

The footstep adjustment (:mod:`ezr.control.step_kernel`) moves *where* the swing foot
lands. A DCM error toward the support foot's outside is one it cannot take: the swing
foot would have to land across the support foot, and it moves at most ``step_inward_m``
toward it. What catches such an error is the support sole itself, its ZMP on the outer
edge, given the time: so when the landing the error asks for passes that limit by
``step_hold_margin_m`` (:func:`inward_need`), the single support is held
``step_hold_s`` longer, once per single support.

The hold is written into the reference as a replan of its timing
(:func:`hold_reference`): from the tick after the trigger on, the plan stands at that
tick's row for the hold (the feet, the joint angles and the pelvis where they are; the
ZMP on the DCM, which then stays where it is, and the CoM going to it as ``ċ = ω (ξ -
c)``), then goes on as planned, every row ``ticks`` later, the CoM's offset at the end
of the hold decaying as ``e^{-ω t}`` (the DCM unchanged). The stabilizer then refreshes
its tables from there (:meth:`ezr.control.dcm.DcmStabilizer.replan` with ``retimed``);
the sim loop's plan arrays are the reference's, so the run's metrics measure against the
held plan. The walk's last ``ticks`` rows, standing after the walk, fall off the end.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ezr.control.step_kernel import P_ELAPSED, P_LENGTH, P_NEXT_DS, dcm_share

if TYPE_CHECKING:
    from ezr.control.estimator import Estimate
    from ezr.control.records import Reference
    from ezr.params.loop import StabilizerParams

__all__ = ["PER_TICK", "StepHold", "hold_reference", "inward_need"]

#: The reference's per-tick arrays a hold shifts (``com`` and ``com_vel`` are rewritten).
PER_TICK = ("q", "zmp", "foot_left", "foot_right", "support", "base_pos", "base_quat",
            "yaw", "pitch")  # fmt: skip


def inward_need(
    error_out_m: float,
    room_m: float,
    left_s: float,
    next_ds_s: float,
    omega: float,
    ankle_share: float,
    deadband_m: float,
) -> float:
    """The landing adjustment toward the support foot a DCM error toward its outside asks.

    The footstep adjustment's arithmetic (:mod:`ezr.control.dcm`, step 2) on the lateral
    axis: the error grown to touch-down, ``e e^{ωt}``, less what the ankles take,
    ``s r (e^{ωt} - 1)``, past the dead band, divided by the step's share ``β`` at
    touch-down.

    Args:
        error_out_m: the DCM error toward the support foot's outside [m].
        room_m: the room from the planned ZMP to the sole's outer edge, shrunk [m].
        left_s: the time left to touch-down [s].
        next_ds_s: the double support after it [s].
        omega: ω [1/s].
        ankle_share: the share ``s`` of the room counted on for the ankles.
        deadband_m: the dead band [m].

    Returns:
        The adjustment toward the support foot [m] (0 or less: none).
    """
    grow = math.exp(omega * left_s)
    excess = error_out_m * grow - ankle_share * max(room_m, 0.0) * (grow - 1.0)
    beta = dcm_share(omega, next_ds_s, -left_s) / math.exp(-omega * left_s)
    return (excess - deadband_m) / beta


def hold_reference(ref: Reference, k0: int, ticks: int, omega: float) -> None:
    """Hold the reference at tick ``k0`` for ``ticks`` ticks, in place (module docstring).

    Args:
        ref: the reference; its arrays from ``k0`` on are rewritten.
        k0: the first tick held (its row is the one that stands).
        ticks: how long it stands [ticks].
        omega: ω [1/s].
    """
    n = ref.t.shape[0]
    ticks = min(ticks, n - k0)
    dt = float(ref.t[1] - ref.t[0])
    for name in PER_TICK:
        values = getattr(ref, name)
        if values is not None:
            values[k0 + ticks :] = values[k0 : n - ticks].copy()
            values[k0 : k0 + ticks] = values[k0]
    c0 = ref.com[k0].copy()
    xi = c0[:2] + ref.com_vel[k0, :2] / omega
    ref.com[k0 + ticks :] = ref.com[k0 : n - ticks].copy()
    ref.com_vel[k0 + ticks :] = ref.com_vel[k0 : n - ticks].copy()
    decay = np.exp(-omega * dt * np.arange(ticks))[:, None]
    ref.com[k0 : k0 + ticks] = c0
    ref.com[k0 : k0 + ticks, :2] = xi + (c0[:2] - xi) * decay
    ref.com_vel[k0 : k0 + ticks] = 0.0
    ref.com_vel[k0 : k0 + ticks, :2] = -omega * (c0[:2] - xi) * decay
    ref.zmp[k0 : k0 + ticks] = xi
    offset = ref.com[k0 + ticks - 1, :2] - c0[:2]
    after = np.exp(-omega * dt * np.arange(1, n - k0 - ticks + 1))[:, None]
    ref.com[k0 + ticks :, :2] += offset * after
    ref.com_vel[k0 + ticks :, :2] -= omega * offset * after


class StepHold:
    """The trigger: whether this tick's single support is to be held (once per support).

    Args:
        params: ``[stabilizer]`` (``step_hold_s``, ``step_hold_margin_m``, the footstep
            adjustment's ``step_inward_m``, ``step_ankle_share``, ``step_deadband_m``,
            ``step_freeze_s``).
        dt: the control period [s].
        omega: ω [1/s].
    """

    def __init__(self, params: StabilizerParams, dt: float, omega: float) -> None:
        self.ticks = round(params.step_hold_s / dt)
        self.limit_m = params.step_inward_limit_m + params.step_hold_margin_m
        self._p, self._dt, self._omega = params, dt, omega
        self._held = -1  # the first tick of the last single support held

    def __call__(
        self,
        k: int,
        support: int,
        timing: NDArray[np.float64],
        est: Estimate,
        dcm_ref: NDArray[np.float64],
        zmp_ref: NDArray[np.float64],
        shrunk: NDArray[np.float64],
        heading: float = 0.0,
    ) -> bool:
        """Whether to hold the single support of tick ``k`` from tick ``k + 1`` on.

        Args:
            k: the control tick.
            support: its support code (0 double, 1 left, 2 right).
            timing: (4,) its phase timing row (``step_kernel.P_*``).
            est: the tick's estimate (its DCM and soles).
            dcm_ref: (2,) the (shifted) plan's DCM, world [m].
            zmp_ref: (2,) the (shifted) plan's ZMP, world [m].
            shrunk: (2,) the sole's half length and width, shrunk by the ZMP margin [m].
            heading: the support sole's planned heading [rad]: its outside is measured
                along its own lateral axis.
        """
        if support == 0:
            return False
        left = timing[P_LENGTH] - timing[P_ELAPSED]
        first = k - round(float(timing[P_ELAPSED]) / self._dt)
        if left <= self._p.step_freeze_s or first == self._held:
            return False
        # The support foot's outside: along the sole's +y on the left foot, -y on the right.
        side = 1.0 if support == 1 else -1.0
        out_x, out_y = -side * math.sin(heading), side * math.cos(heading)
        error = out_x * float(est.dcm[0] - dcm_ref[0]) + out_y * float(est.dcm[1] - dcm_ref[1])
        if error <= 0.0:
            return False
        sole = est.sole[support - 1]
        room = out_x * float(sole[0] - zmp_ref[0]) + out_y * float(sole[1] - zmp_ref[1])
        room += float(shrunk[1])
        p = self._p
        need = inward_need(error, room, float(left), float(timing[P_NEXT_DS]), self._omega,
                           p.step_ankle_share, p.step_deadband_m)  # fmt: skip
        if need <= self.limit_m:
            return False
        self._held = first
        return True
