"""The stabilizer's DCM feedback, CoM correction, foot heights and foot damping, compiled.

Steps 3-5 and 7 of :mod:`ezr.control.dcm`, in scalar loops under numba (one 1 ms tick
is a few hundred scalar operations on 2- and 3-vectors, which as numpy calls would cost
a microsecond each). Index conventions: foot 0 is the left, 1 the right; support codes
0 double, 1 left, 2 right (as in :mod:`ezr.pattern`).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba
import numpy as np
from numpy.typing import NDArray

from ezr.control.groups import float_group
from ezr.control.plan_arrays import PlanArrays, plan_views
from ezr.planning.support_polygon import clamp, in_sole

__all__ = ["S_DELTA_C", "S_DELTA_V", "S_INTEGRAL", "S_SIZE", "S_SWING_DZ", "S_SWING_FOOT",
           "S_Z_DIFF", "DampingGains", "FeedbackGains", "feedback", "foot_damping"]  # fmt: skip

_FloatArray = NDArray[np.float64]

#: Slots of the stabilizer's state vector: the DCM error's integral (2), the CoM
#: correction (2) and its rate (2), the leg length difference, the swing foot's height
#: offset, the foot that swung last.
S_INTEGRAL, S_DELTA_C, S_DELTA_V, S_Z_DIFF, S_SWING_DZ, S_SWING_FOOT = 0, 2, 4, 6, 7, 8
#: Length of the stabilizer's state vector.
S_SIZE = 9


class FeedbackGains(NamedTuple):
    """The DCM feedback's gains and limits (:class:`~ezr.params.loop.StabilizerParams`).

    Attributes:
        dcm_gain: k [1/s].
        integral_gain: k_i [1/s].
        max_com_offset_m: the largest CoM correction [m].
        force_gain: the foot force difference gain [m/(N·s)].
        force_recovery_s: its recovery time [s].
        max_height_offset_m: the largest foot height offset [m].
        swing_gain: the swing height correction's gain [1/s].
        dt: the control period [s].
        omega: ω [1/s].
        landing_s: the time constant of the landed foot's let-down [s].
        landing_speed_mps: its largest speed [m/s].
    """

    dcm_gain: float
    integral_gain: float
    max_com_offset_m: float
    force_gain: float
    force_recovery_s: float
    max_height_offset_m: float
    swing_gain: float
    dt: float
    omega: float
    landing_s: float
    landing_speed_mps: float

    def group(self) -> NDArray[np.void]:
        """The gains as the kernels take them: a one-element record array."""
        return float_group(self)


class DampingGains(NamedTuple):
    """Foot damping's gains and limits.

    Attributes:
        damping: D [N·m·s/rad].
        recovery_s: the offsets' recovery time T [s].
        max_offset_rad: the largest ankle offset [rad].
        dt: the control period [s].
        double_support_scale: D's scale in double support.
        level_gain: the airborne foot's levelling gain [1/s].
    """

    damping: float
    recovery_s: float
    max_offset_rad: float
    dt: float
    double_support_scale: float
    level_gain: float

    def group(self) -> NDArray[np.void]:
        """The gains as the kernels take them: a one-element record array."""
        return float_group(self)


@numba.njit(cache=True)
def _corrected_zmp(
    k: int,
    support: int,
    dcm: _FloatArray,
    centers: _FloatArray,
    sole_yaw: _FloatArray,
    plan: PlanArrays,
    shrunk: _FloatArray,
    g: FeedbackGains,
    state: _FloatArray,
    desired: _FloatArray,
) -> None:  # pragma: no cover - compiled
    """``p_d = p_ref + (1 + k/ω) e + k_i ∫e``, clamped to the support soles; ∫e updated."""
    e0 = dcm[0] - plan.dcm[k, 0]
    e1 = dcm[1] - plan.dcm[k, 1]
    kd, ki, om = g.dcm_gain, g.integral_gain, g.omega
    want = np.empty(2)
    want[0] = plan.zmp[k, 0] + (1.0 + kd / om) * e0 + ki * state[S_INTEGRAL]
    want[1] = plan.zmp[k, 1] + (1.0 + kd / om) * e1 + ki * state[S_INTEGRAL + 1]
    clamped = clamp(want, centers, shrunk, support, sole_yaw)
    if clamped[0] == want[0] and clamped[1] == want[1]:  # no wind-up while saturated
        state[S_INTEGRAL] += e0 * g.dt
        state[S_INTEGRAL + 1] += e1 * g.dt
    desired[0], desired[1] = clamped[0], clamped[1]


@numba.njit(cache=True)
def _com_correction(
    k: int,
    com_est: _FloatArray,
    plan: PlanArrays,
    g: FeedbackGains,
    state: _FloatArray,
    desired: _FloatArray,
) -> None:  # pragma: no cover - compiled
    """Integrate ``Δc̈ = ω² ((ĉ - c_ref) - (p_d - p_ref))``, ``|Δc|`` capped."""
    om, dt, max_c = g.omega, g.dt, g.max_com_offset_m
    for a in range(2):
        dp = desired[a] - plan.zmp[k, a]
        deviation = com_est[a] - plan.com[k, a]  # measured, not the commanded Δc
        state[S_DELTA_V + a] += om * om * (deviation - dp) * dt
        state[S_DELTA_C + a] += state[S_DELTA_V + a] * dt
    norm = math.hypot(state[S_DELTA_C], state[S_DELTA_C + 1])
    if norm > max_c:
        for a in range(2):
            state[S_DELTA_C + a] *= max_c / norm
            state[S_DELTA_V + a] = 0.0


@numba.njit(cache=True)
def _leg_length_difference(
    support: int,
    centers: _FloatArray,
    normal_force: _FloatArray,
    g: FeedbackGains,
    state: _FloatArray,
    desired: _FloatArray,
) -> float:  # pragma: no cover - compiled
    """Foot force difference control: the new leg length difference [m] (in ``state``)."""
    rate = 0.0
    if support == 0:
        ax, ay = centers[0, 0] - centers[1, 0], centers[0, 1] - centers[1, 1]
        share = ((desired[0] - centers[1, 0]) * ax + (desired[1] - centers[1, 1]) * ay) / (
            ax * ax + ay * ay)  # fmt: skip
        share = min(max(share, 0.0), 1.0)
        total = normal_force[0] + normal_force[1]
        wanted = (2.0 * share - 1.0) * total  # f_left - f_right wanted
        rate = g.force_gain * (wanted - (normal_force[0] - normal_force[1]))
    z_diff = state[S_Z_DIFF] + (rate - state[S_Z_DIFF] / g.force_recovery_s) * g.dt
    z_diff = min(max(z_diff, -g.max_height_offset_m), g.max_height_offset_m)
    state[S_Z_DIFF] = z_diff
    return z_diff


@numba.njit(cache=True)
def _swing_height(
    k: int,
    support: int,
    sole_est: _FloatArray,
    g: FeedbackGains,
    clearance: _FloatArray,
    state: _FloatArray,
    soles: _FloatArray,
) -> None:  # pragma: no cover - compiled
    """Hold the swing sole at its planned height above the support sole; let it down."""
    dt, max_h = g.dt, g.max_height_offset_m
    dz = state[S_SWING_DZ]
    if support != 0:
        stance = 0 if support == 1 else 1
        swing = 1 - stance
        planned = soles[swing, 2] - soles[stance, 2] + clearance[k]
        measured = sole_est[swing, 2] - sole_est[stance, 2] - dz
        dz += g.swing_gain * dt * (planned - measured - dz)
        dz = min(max(dz, -max_h), max_h)
        soles[swing, 2] += dz
        state[S_SWING_FOOT] = swing
    else:  # the foot that swung comes down on the floor within a few ticks, not fast
        cap = g.landing_speed_mps * dt
        dz -= min(max(dz / g.landing_s * dt, -cap), cap)
        soles[int(state[S_SWING_FOOT]), 2] += dz
    state[S_SWING_DZ] = dz


@numba.njit(cache=True)
def feedback(
    k: int,
    support: int,
    dcm: _FloatArray,
    com_est: _FloatArray,
    sole_est: _FloatArray,
    sole_yaw: _FloatArray,
    normal_force: _FloatArray,
    plan_table: NDArray[np.void],
    shrunk: _FloatArray,
    gains_group: NDArray[np.void],
    clearance: _FloatArray,
    state: _FloatArray,
    desired: _FloatArray,
    com_cmd: _FloatArray,
    soles: _FloatArray,
) -> None:  # pragma: no cover - compiled
    """DCM feedback, the CoM correction and the foot heights of tick ``k``.

    ``plan_table`` is the plan (:meth:`~ezr.control.plan_arrays.PlanArrays.table`),
    ``gains_group`` the gains (:meth:`FeedbackGains.group`).

    The corrected ZMP is clamped to the support soles at their estimated centers
    (``sole_est``) and headings (``sole_yaw``); ``clearance`` is the landing clearance
    per tick [m]. ``state`` (the ``S_*`` slots) is updated; outputs: ``desired`` (the
    corrected ZMP), ``com_cmd`` (the commanded CoM) and ``soles`` (the commanded sole
    centers, left and right).
    """
    plan = plan_views(plan_table)
    gains = gains_group[0]
    centers = sole_est[:, :2]
    _corrected_zmp(k, support, dcm, centers, sole_yaw, plan, shrunk, gains, state, desired)
    _com_correction(k, com_est, plan, gains, state, desired)
    for a in range(3):
        soles[0, a] = plan.foot_left[k, a]
        soles[1, a] = plan.foot_right[k, a]
    z_diff = _leg_length_difference(support, centers, normal_force, gains, state, desired)
    soles[0, 2] -= 0.5 * z_diff
    soles[1, 2] += 0.5 * z_diff
    _swing_height(k, support, sole_est, gains, clearance, state, soles)
    for a in range(3):
        com_cmd[a] = plan.com[k, a]
    com_cmd[0] += state[S_DELTA_C]
    com_cmd[1] += state[S_DELTA_C + 1]


@numba.njit(cache=True)
def foot_damping(
    k: int,
    support: int,
    contact: NDArray[np.bool_],
    normal_force: _FloatArray,
    foot_cop: _FloatArray,
    sole_est: _FloatArray,
    sole_yaw: _FloatArray,
    ankle_axes: _FloatArray,
    sole_tilt: _FloatArray,
    desired: _FloatArray,
    zmp_ref: _FloatArray,
    shrunk: _FloatArray,
    gains_group: NDArray[np.void],
    ankle: _FloatArray,
    ankle_col: NDArray[np.int64],
    ctrl: _FloatArray,
    torque: _FloatArray,
) -> None:  # pragma: no cover - compiled
    """Foot damping on the loaded support feet, levelling of the others; into ``ctrl``.

    ``ankle`` (2, 2) is the state (rotation about world x, y per foot), ``torque``
    (2, 2) the measured ankle torques out (NaN for a foot not under foot damping). A
    foot off the floor is turned level, ``δθ̇ = -k θ`` with ``θ`` its sole's measured
    rotation (``sole_tilt``): when the support foot rolls onto an edge the whole robot
    turns with it, and the swing foot would land on its own edge. Any other foot (with
    a levelling gain of 0, one in the air too) lets its offset decay, ``δθ̇ = -δθ / T``.
    In double support each foot's CoP is driven to its sole center plus the corrected
    ZMP's offset from the point between the sole centers that the feet's loads weigh
    (then the CoPs, weighted by the loads, sum to the corrected ZMP), kept inside its
    sole, turned by its heading (``sole_yaw``). ``gains_group`` is the gains
    (:meth:`DampingGains.group`).
    """
    gains = gains_group[0]
    damping, t_rec, max_a, dt = gains.damping, gains.recovery_s, gains.max_offset_rad, gains.dt
    ds_scale, k_level = gains.double_support_scale, gains.level_gain
    # In double support the feet share the corrected ZMP's offset from the point between
    # the sole centers that their loads weigh: their CoPs, so offset, sum to it.
    shift_x, shift_y = desired[0] - zmp_ref[k, 0], desired[1] - zmp_ref[k, 1]
    load = normal_force[0] + normal_force[1]
    if support == 0 and load > 0.0:
        left = normal_force[0] / load
        shift_x = desired[0] - (left * sole_est[0, 0] + (1.0 - left) * sole_est[1, 0])
        shift_y = desired[1] - (left * sole_est[0, 1] + (1.0 - left) * sole_est[1, 1])
    for i in range(2):
        r0 = 0.0
        r1 = 0.0
        torque[i, 0] = np.nan
        torque[i, 1] = np.nan
        supports = support == 0 or (support == 1 and i == 0) or (support == 2 and i == 1)
        airborne = not contact[i] and k_level > 0.0
        if airborne:  # level it
            ankle[i, 0] = min(max(ankle[i, 0] - k_level * sole_tilt[i, 0] * dt, -max_a), max_a)
            ankle[i, 1] = min(max(ankle[i, 1] - k_level * sole_tilt[i, 1] * dt, -max_a), max_a)
        elif contact[i] and supports:
            cx, cy = sole_est[i, 0], sole_est[i, 1]
            if support == 0:  # each foot takes the correction's shift
                tx, ty = in_sole(cx, cy, shift_x, shift_y, sole_yaw[i], shrunk[0], shrunk[1])
            else:
                tx, ty = desired[0], desired[1]
            fz = normal_force[i]
            # Floor torque about the sole center, τ = (y f_z, -x f_z) of the CoP offset.
            tau0 = (foot_cop[i, 1] - cy) * fz
            tau1 = -(foot_cop[i, 0] - cx) * fz
            torque[i, 0] = tau0
            torque[i, 1] = tau1
            d = damping * ds_scale if support == 0 else damping
            r0 = (tau0 - (ty - cy) * fz) / d
            r1 = (tau1 + (tx - cx) * fz) / d
        if not airborne:
            ankle[i, 0] = min(max(ankle[i, 0] + (r0 - ankle[i, 0] / t_rec) * dt, -max_a), max_a)
            ankle[i, 1] = min(max(ankle[i, 1] + (r1 - ankle[i, 1] / t_rec) * dt, -max_a), max_a)
        _ankle_joints(i, ankle, ankle_axes, ankle_col, ctrl)


@numba.njit(cache=True)
def _ankle_joints(
    i: int,
    ankle: _FloatArray,
    ankle_axes: _FloatArray,
    ankle_col: NDArray[np.int64],
    ctrl: _FloatArray,
) -> None:  # pragma: no cover - compiled
    """Add foot ``i``'s world rotation (x, y) offset to its ankle (roll, pitch) joints.

    Solves ``axes · o = a`` for the joint offsets ``o``.
    """
    a0, a1 = ankle[i, 0], ankle[i, 1]
    m00, m01 = ankle_axes[i, 0, 0], ankle_axes[i, 0, 1]
    m10, m11 = ankle_axes[i, 1, 0], ankle_axes[i, 1, 1]
    det = m00 * m11 - m01 * m10
    if det != 0.0:
        ctrl[ankle_col[2 * i]] += (m11 * a0 - m01 * a1) / det
        ctrl[ankle_col[2 * i + 1]] += (m00 * a1 - m10 * a0) / det
