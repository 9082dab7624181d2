"""The stabilizer's footstep adjustment, compiled (step 2 of :mod:`ezr.control.dcm`).

In single support, the DCM error that the ankles cannot absorb by touch-down moves the
landing foot; the swing foot goes there by a minimum-jerk path re-planned every tick,
and the rest of the plan (ZMP, DCM, CoM) is shifted with it. Index conventions: foot 0
is the left, 1 the right; support codes 0 double, 1 left, 2 right.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba
import numpy as np
from numpy.typing import NDArray

from ezr.control.groups import float_group
from ezr.control.plan_arrays import PlanArrays, plan_views

__all__ = ["P_ELAPSED", "P_END_SHARE", "P_LENGTH", "P_NEXT_DS", "T_FOOT", "T_SIZE",
           "T_SUPPORT", "StepGains", "dcm_share", "step_adjust"]  # fmt: skip

_FloatArray = NDArray[np.float64]

#: Slots of the step adjustment's state vector: each foot's horizontal offset (left x,
#: y, right x, y), the swing offset's velocity and acceleration, the plan offset the
#: phase starts from and the one it goes to, the CoM reference offset, the last support,
#: the filtered adjustment, each foot's offset aimed at before the plan followed its landing.
T_FOOT, T_VEL, T_ACC, T_FROM, T_TO, T_COM, T_SUPPORT, T_NEED, T_AIM = (
    0, 4, 6, 8, 10, 12, 14, 15, 17)  # fmt: skip
#: Length of the step adjustment's state vector.
T_SIZE = 21
#: Columns of the step adjustment's timing table: time into the phase, the phase's
#: length, the length of the double support after a single support, and the share of
#: the new foot's offset a double support ends on (1, or 0.5 for the last one).
P_ELAPSED, P_LENGTH, P_NEXT_DS, P_END_SHARE = 0, 1, 2, 3


class StepGains(NamedTuple):
    """The footstep adjustment's gains and limits.

    Attributes:
        omega: ω [1/s].
        dt: the control period [s].
        max_step_m: the largest adjustment forward, backward and outward [m].
        max_inward_m: the largest inward one [m].
        deadband_m: the dead band [m].
        ankle_share: the share of the sole the ankles take.
        freeze_s: the time before touch-down after which the landing spot is fixed [s].
        filter_s: the adjustment's filter time constant [s].
        ds_cap_s: the longest double support the step's share ``β`` is counted over [s].
        landing_follow: the share of a landed foot's position error (its estimated sole
            center against the plan's, adjustments included) the plan is shifted by, as
            if the step had been adjusted there (0 to 1), at touch-down and when the foot
            takes the support.
        landing_return: the share of the plan's shift each step gives back, aiming the
            landing foot that much closer to its planned spot (0 to 1).
    """

    omega: float
    dt: float
    max_step_m: float
    max_inward_m: float
    deadband_m: float
    ankle_share: float
    freeze_s: float
    filter_s: float
    ds_cap_s: float
    landing_follow: float = 0.0
    landing_return: float = 0.0

    def group(self) -> NDArray[np.void]:
        """The gains as the kernels take them: a one-element record array."""
        return float_group(self)


@numba.njit(cache=True)
def dcm_share(omega: float, length: float, elapsed: float) -> float:  # pragma: no cover
    """The DCM's share of a ZMP offset ramped in over a double support (0 to 1).

    The ZMP offset ramps linearly from 0 at the start of a double support of ``length``
    to 1 at its end and stays; the DCM that agrees with it, ``ξ(t) = ∫ ω e^{-ω(s-t)}
    p(s) ds``, is this share of the offset ``elapsed`` into the double support (negative:
    before it).
    """
    if length <= 0.0:
        return math.exp(omega * elapsed) if elapsed < 0.0 else 1.0
    if elapsed < 0.0:
        return (1.0 - math.exp(-omega * length)) / (omega * length) * math.exp(omega * elapsed)
    rest = max(length - elapsed, 0.0)
    decay = math.exp(-omega * rest)
    a = elapsed / length
    return a * (1.0 - decay) + ((1.0 - decay) / omega - rest * decay) / length + decay


@numba.njit(cache=True)
def _begin_phase(
    k: int,
    support: int,
    sole_est: _FloatArray,
    plan: PlanArrays,
    follow: float,
    back: float,
    state: _FloatArray,
) -> None:  # pragma: no cover - compiled
    """A phase begins: set up the step adjustment's state for it.

    A single support starts from the stance foot's offset; after a step, the double
    support puts the swing foot's offset where it went: the adjustment's target moved
    ``follow`` of the way to where the foot is estimated to have landed. The single
    support after it follows the foot again, where it is when it takes the support: a
    soft swing leg's foot touches down short of its spot and settles on over the double
    support (the G1 at its vendor's gains: 1.1 mm short at touch-down, 1.2 mm on within
    0.1 s), and a plan that followed only the touch-down walked 1.1 mm short a step.
    A single support's landing target starts ``back`` of the stance foot's offset closer
    to the planned spot (:func:`_landing_target` keeps it there).
    """
    if support != 0:  # single support: the plan so far is the stance foot's offset
        stance = 0 if support == 1 else 1
        if follow > 0.0 and state[T_SUPPORT] == 0.0:  # follow it again, settled
            planned = plan.foot_left if stance == 0 else plan.foot_right
            for a in range(2):
                aim = state[T_AIM + 2 * stance + a]
                settled = sole_est[stance, a] - planned[k, a]
                state[T_FOOT + 2 * stance + a] = aim + follow * (settled - aim)
        for a in range(2):
            state[T_FROM + a] = state[T_FOOT + 2 * stance + a]
            state[T_TO + a] = state[T_FROM + a] * (1.0 - back)
            state[T_VEL + a] = 0.0
            state[T_ACC + a] = 0.0
            state[T_NEED + a] = 0.0
    elif state[T_SUPPORT] > 0.0:  # double support after a step: the foot is down
        swing = 1 if int(state[T_SUPPORT]) == 1 else 0
        planned = plan.foot_left if swing == 0 else plan.foot_right
        for a in range(2):
            landed = sole_est[swing, a] - planned[k, a]
            state[T_AIM + 2 * swing + a] = state[T_TO + a]
            state[T_TO + a] += follow * (landed - state[T_TO + a])
            state[T_FOOT + 2 * swing + a] = state[T_TO + a]
    state[T_SUPPORT] = support


@numba.njit(cache=True)
def _landing_target(
    k: int,
    stance: int,
    swing: int,
    left: float,
    weight: float,
    next_ds: float,
    dcm: _FloatArray,
    sole_est: _FloatArray,
    plan: PlanArrays,
    shrunk: _FloatArray,
    g: StepGains,
    state: _FloatArray,
) -> None:  # pragma: no cover - compiled
    """Filter the landing foot's adjustment toward what the ankles cannot absorb."""
    om = g.omega
    grow = math.exp(om * left)
    # ... and at touch-down, over a walking step's double support at most: the walk's
    # last, longer one has the time to leave the rest to the ankles.
    counted = weight if next_ds <= g.ds_cap_s else dcm_share(om, g.ds_cap_s, -left)
    beta = counted / math.exp(-om * left)
    outward = 1.0 if swing == 0 else -1.0
    max_step, max_in = g.max_step_m, g.max_inward_m
    for a in range(2):
        # Against the plan as its return alone has shifted it (the DCM's share of it).
        e = dcm[a] - plan.dcm[k, a] - state[T_FROM + a] * (1.0 - weight * g.landing_return)
        centre = sole_est[stance, a]
        p = plan.zmp[k, a] + state[T_FROM + a]
        room = (centre + shrunk[a] - p) if e > 0.0 else (p - centre + shrunk[a])
        excess = abs(e) * grow - g.ankle_share * max(room, 0.0) * (grow - 1.0)
        need = math.copysign(max(excess - g.deadband_m, 0.0), e) / beta
        if a == 0:
            need = min(max(need, -max_step), max_step)
        elif outward > 0.0:
            need = min(max(need, -max_in), max_step)
        else:
            need = min(max(need, -max_step), max_in)
        state[T_NEED + a] += (need - state[T_NEED + a]) * min(g.dt / g.filter_s, 1.0)
        state[T_TO + a] = state[T_FROM + a] * (1.0 - g.landing_return) + state[T_NEED + a]


@numba.njit(cache=True)
def _min_jerk_swing(
    swing: int, left: float, dt: float, state: _FloatArray
) -> None:  # pragma: no cover - compiled
    """One tick of the minimum-jerk path from where the swing offset is to the target."""
    for a in range(2):
        i = T_FOOT + 2 * swing + a
        x0, v0, a0, xf = state[i], state[T_VEL + a], state[T_ACC + a], state[T_TO + a]
        if left <= dt:
            state[i], state[T_VEL + a], state[T_ACC + a] = xf, 0.0, 0.0
            continue
        if x0 == xf and v0 == 0.0 and a0 == 0.0:
            continue
        t = left
        c3 = (20.0 * (xf - x0) - 12.0 * v0 * t - 3.0 * a0 * t * t) / (2.0 * t**3)
        c4 = (30.0 * (x0 - xf) + 16.0 * v0 * t + 3.0 * a0 * t * t) / (2.0 * t**4)
        c5 = (12.0 * (xf - x0) - 6.0 * v0 * t - a0 * t * t) / (2.0 * t**5)
        h = dt
        state[i] = x0 + v0 * h + 0.5 * a0 * h * h + c3 * h**3 + c4 * h**4 + c5 * h**5
        state[T_VEL + a] = v0 + a0 * h + 3.0 * c3 * h * h + 4.0 * c4 * h**3 + 5.0 * c5 * h**4
        state[T_ACC + a] = a0 + 6.0 * c3 * h + 12.0 * c4 * h * h + 20.0 * c5 * h**3


@numba.njit(cache=True)
def _shift_plan(
    k: int,
    weight: float,
    ramp: float,
    plan: PlanArrays,
    g: StepGains,
    state: _FloatArray,
    out: PlanArrays,
) -> None:  # pragma: no cover - compiled
    """Row ``k`` of ``out``: the plan shifted by the adjustments so far."""
    for a in range(2):
        step = state[T_TO + a] - state[T_FROM + a]
        xi = state[T_FROM + a] + weight * step
        out.dcm[k, a] = plan.dcm[k, a] + xi
        out.zmp[k, a] = plan.zmp[k, a] + state[T_FROM + a] + ramp * step
        # The CoM that agrees with that DCM: ċ = ω (ξ - c).
        state[T_COM + a] += g.omega * (xi - state[T_COM + a]) * g.dt
    out.com[k, 0] = plan.com[k, 0] + state[T_COM]
    out.com[k, 1] = plan.com[k, 1] + state[T_COM + 1]
    out.com[k, 2] = plan.com[k, 2]
    for a in range(3):
        out.foot_left[k, a] = plan.foot_left[k, a]
        out.foot_right[k, a] = plan.foot_right[k, a]
    for a in range(2):
        out.foot_left[k, a] += state[T_FOOT + a]
        out.foot_right[k, a] += state[T_FOOT + 2 + a]


@numba.njit(cache=True)
def step_adjust(
    k: int,
    support: int,
    dcm: _FloatArray,
    sole_est: _FloatArray,
    plan_table: NDArray[np.void],
    timing: _FloatArray,
    shrunk: _FloatArray,
    gains_group: NDArray[np.void],
    state: _FloatArray,
    out_table: NDArray[np.void],
) -> None:  # pragma: no cover - compiled
    """Footstep adjustment: move the landing foot by what the ankles cannot absorb.

    ``state`` (the ``T_*`` slots) is updated; row ``k`` of ``out``'s arrays gets
    ``plan`` shifted by the adjustments so far (see :mod:`ezr.control.dcm`); ``timing``
    is the phase timing table (the ``P_*`` columns). ``plan_table`` and ``out_table`` are
    plan tables (:meth:`~ezr.control.plan_arrays.PlanArrays.table`), ``gains_group`` the
    gains (:meth:`StepGains.group`).
    """
    plan, out = plan_views(plan_table), plan_views(out_table)
    gains = gains_group[0]
    elapsed, length = timing[k, P_ELAPSED], timing[k, P_LENGTH]
    if support != int(state[T_SUPPORT]):  # a phase begins
        _begin_phase(k, support, sole_est, plan, gains.landing_follow, gains.landing_return,
                     state)  # fmt: skip
    if support != 0:
        stance = 0 if support == 1 else 1
        swing = 1 - stance
        left = length - elapsed
        next_ds = timing[k, P_NEXT_DS]
        weight = dcm_share(gains.omega, next_ds, -left)  # the DCM's share of the step now
        if left > gains.freeze_s:
            _landing_target(k, stance, swing, left, weight, next_ds, dcm, sole_est, plan,
                            shrunk, gains, state)  # fmt: skip
        _min_jerk_swing(swing, left, gains.dt, state)
        ramp = 0.0
    else:
        end = timing[k, P_END_SHARE]
        weight = end * dcm_share(gains.omega, length, elapsed)
        ramp = end * min(elapsed / length, 1.0) if length > 0.0 else end
    _shift_plan(k, weight, ramp, plan, gains, state, out)
