"""How large a push a walk can survive at all: the pendulum's capturability bound.

On the linear inverted pendulum (CoM at height ``z_c``, ``ω = sqrt(g / z_c)``, mass
``m``) a horizontal force ``f`` on the CoM moves the DCM ``ξ = c + ċ/ω`` as

    ξ̇ = ω (ξ - p) + f / (m ω),

``p`` the ZMP. A controller can do no better against a push of ``F`` along the unit
vector ``d`` than hold ``p`` on the support sole's edge farthest along ``d``, ``e_s``,
from the push's first instant. With ``u = ξ·d - e_s`` (negative: the DCM is inside the
sole), ``u̇ = ω u + F/(m ω)`` during the push of length ``T`` and ``u̇ = ω u`` after it:

    u(T) = u₀ e^{ωT} + F (e^{ωT} - 1) / (m ω²).

- **Ankles alone** (no step, or a step that cannot reach farther along ``d`` than the
  sole, as toward the support foot's outside): the DCM must not leave the sole,
  ``u(T) ≤ 0``, so ``F ≤ -u₀ m ω² / (1 - e^{-ωT})``.
- **Ankles and one step** landing ``τ`` after the push ends (at the planned touch-down)
  on a sole whose farthest edge along ``d`` is ``e_n`` (the planned foot moved by as much
  as the footstep adjustment allows): a DCM inside the new support polygon is captured,
  ``e_s + u(T) e^{ωτ} ≤ e_n``, so ``F ≤ ((e_n - e_s) e^{-ωτ} - u₀ e^{ωT}) m ω² /
  (e^{ωT} - 1)``.

- **Ankles and two steps**: the first step lands as above; in the double support that
  follows the ZMP is held on the farther of the two soles' edges along ``d``, ``e_d =
  max(e_s, e_n)``, for ``T_d``; in the landed foot's single support of ``T_1`` on its edge
  ``e_n``; then the support foot steps, onto a sole whose farthest edge along ``d`` is
  ``e_2`` (its planned landing moved by as much as the adjustment allows), and the DCM
  must be inside the support polygon then, ``ξ ≤ e_f = max(e_n, e_2)``: going back through
  the phases, ``F ≤ (u_m e^{-ωτ} - u₀ e^{ωT}) m ω² / (e^{ωT} - 1)`` with ``u_m = e_d - e_s
  + (e_n - e_d + (e_f - e_n) e^{-ωT_1}) e^{-ωT_d}``. Toward the support foot's outside
  the first step lands on the inside, ``e_n < e_s``: its single support lets the DCM run
  on from ``e_n``, and the second step helps only if that support is short.

With ``ankles`` (:class:`AnkleReach`) each sole reaches no farther than the ankle's torque
limits let the CoP go under the robot's weight ``m g``: ``a_x - τ_p / (m g) ≤ x ≤ a_x +
τ_p / (m g)`` from the ankle's axes at ``(a_x, a_y)`` (``τ_p`` the pitch limit; ``y`` with
the roll limit), where that is short of the sole's edge; a soft, weak ankle leaves part
of the sole out of reach (the G1's 35 N·m ankle pitch, 35 mm behind its sole center: 72 of
the 85 mm to its toe).

The bound is the largest of the three. A push at height ``h`` above the sole on a robot
that tips as one rigid body about the sole's edge (its ankles saturated) acts as
``F h / z_c`` on the CoM (the moment about the edge: ``m z_c² θ̈ = m g z_c θ + F h``), so
``push_height_m`` divides the bound by ``h / z_c``; a robot that bends at its joints lies
between the two. Each is an upper bound: a real robot's ZMP reaches the edge late
(estimation, servos) and the leg must reach the step; a cross-over step (the swing foot
landing beyond the support foot, along ``d``) is the one-step bound with a larger
``step_inward_m``; the upper body's angular momentum (a hip strategy) is outside the
model.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from ezr.errors import ConfigError
from ezr.pattern import SUPPORT_LEFT, SUPPORT_RIGHT

if TYPE_CHECKING:
    import mujoco

    from ezr.pattern import Pattern
    from ezr.sim.loop import Push

__all__ = ["AnkleReach", "PushBound", "ankle_reach", "push_bound"]


@dataclass(frozen=True)
class PushBound:
    """The capturability bound of one push (:func:`push_bound`).

    Attributes:
        ankle_n: the largest force the ankles alone can stop, on the pendulum [N].
        step_n: the largest force the ankles and one adjusted step can stop (never
            below ``ankle_n``) [N].
        step_needed_m: how far along the push the landing foot must move beyond its
            planned place to stop the push's own force (0 if the ankles suffice); toward
            the support foot's outside this is a cross-over step [m].
        support: the support foot at the push's start, ``left`` or ``right``.
        two_steps_n: the largest force the ankles and two adjusted steps can stop (never
            below ``step_n``; ``step_n`` when the walk plans no second step) [N].
    """

    ankle_n: float
    step_n: float
    step_needed_m: float
    support: str
    two_steps_n: float


@dataclass(frozen=True)
class AnkleReach:
    """What an ankle's torque lets its sole's CoP reach (:func:`ankle_reach` reads a model's).

    Attributes:
        offset_m: where the ankle's pitch and roll axes cross the sole, from its center,
            in its axes (x forward, y to the left) [m].
        torque_nm: the ankle pitch and roll actuators' torque limits [N·m].
    """

    offset_m: tuple[float, float]
    torque_nm: tuple[float, float]


def ankle_reach(model: mujoco.MjModel, robot: str) -> AnkleReach:
    """The right ankle's :class:`AnkleReach` of a packaged robot's model, standing.

    The axes' point is the ankle pitch joint's anchor, taken into the sole site's axes at
    the standing keyframe; a joint whose actuator has no force limit reaches the whole
    sole (an infinite limit).
    """
    import mujoco

    from ezr.robots.registry import get_robot

    spec = get_robot(robot)
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key(spec.stand_key).id)
    mujoco.mj_kinematics(model, data)
    site = model.site(spec.sole_sites["right"]).id
    pitch, roll = (model.joint(spec.leg_joints["right"][i]).id for i in (4, 5))
    offset = data.site_xmat[site].reshape(3, 3).T @ (data.xanchor[pitch] - data.site_xpos[site])

    def limit(joint: int) -> float:
        on = np.flatnonzero(model.actuator_trnid[:, 0] == joint)
        limited = on.size and model.actuator_forcelimited[on[0]]
        return float(model.actuator_forcerange[on[0], 1]) if limited else math.inf

    return AnkleReach((float(offset[0]), float(offset[1])), (limit(pitch), limit(roll)))


def _cop_box(
    foot_half_m: tuple[float, float], margin: float, ankle: AnkleReach | None, weight: float
) -> np.ndarray:
    """(4,) where the CoP may be on a sole, from its center: x from, x to, y from, y to."""
    hx, hy = (max(h - margin, 0.0) for h in foot_half_m)
    box = np.array([-hx, hx, -hy, hy])
    if ankle is not None:
        (ax, ay), (tp, tr) = ankle.offset_m, ankle.torque_nm
        reach = np.array([ax - tp / weight, ax + tp / weight, ay - tr / weight, ay + tr / weight])
        box = np.array([max(box[0], reach[0]), min(box[1], reach[1]),
                        max(box[2], reach[2]), min(box[3], reach[3])])  # fmt: skip
    return box


def _extent(box: np.ndarray, d: np.ndarray) -> float:
    """How far a level, forward-facing sole's CoP box (:func:`_cop_box`) reaches along ``d``."""
    return float(
        (box[1] if d[0] >= 0 else box[0]) * d[0] + (box[3] if d[1] >= 0 else box[2]) * d[1]
    )


def push_bound(
    pattern: Pattern,
    push: Push,
    foot_half_m: tuple[float, float],
    *,
    zmp_margin_m: float = 0.0,
    step_max_m: float = 0.0,
    step_inward_m: float = 0.0,
    push_height_m: float | None = None,
    second_support_s: float | None = None,
    ankles: AnkleReach | None = None,
) -> PushBound:
    """The largest push of ``push``'s direction, start and length the walk can stop.

    Args:
        pattern: the planned walk (its CoM, DCM and footsteps, ``meta`` mass, CoM
            height and gravity).
        push: where and when (its force's horizontal direction; its magnitude only
            for ``step_needed_m``). It must start and end in one single support.
        foot_half_m: the sole's half length and half width [m].
        zmp_margin_m: the ZMP is kept this far inside each sole [m].
        step_max_m: the landing foot may move this far forward, backward and outward
            [m] (0: no footstep adjustment, the step lands as planned).
        step_inward_m: ... and this far toward the support foot [m].
        push_height_m: the push's height above the support sole, on a robot tipping as
            one rigid body [m]; None: at the CoM (the pendulum's own bound).
        second_support_s: the first landed foot's single support before the second step
            [s]; None: the plan's.
        ankles: the ankles' reach under the robot's weight (every sole's); None: the
            whole sole.

    Raises:
        ConfigError: the push has no horizontal direction, or does not lie within one
            single support of the walk.
    """
    magnitude, d, phase = _checked(pattern, push, push_height_m, second_support_s)
    t0, t_end = push.start_s, push.start_s + push.duration_s
    meta = pattern.meta
    mass, gravity = float(meta["mass"]), float(meta["gravity"])
    k0 = int(np.searchsorted(pattern.t, t0))
    stance_code = int(pattern.support[k0])
    stance = pattern.foot_left if stance_code == SUPPORT_LEFT else pattern.foot_right
    swing = pattern.foot_right if stance_code == SUPPORT_LEFT else pattern.foot_left
    k_down = min(int(np.searchsorted(pattern.t, phase["t_end"])), len(pattern.t) - 1)
    z_c = float(pattern.com_pos[k0, 2] - stance[k0, 2])
    omega = math.sqrt(gravity / z_c)
    box = _cop_box(foot_half_m, zmp_margin_m, ankles, mass * gravity)
    dcm0 = pattern.com_pos[k0, :2] + pattern.com_vel[k0, :2] / omega
    e_s = float(stance[k0, :2] @ d) + _extent(box, d)
    u0 = float(dcm0 @ d) - e_s
    # The landing foot's adjustment box: x within ±step_max, y outward step_max, inward
    # step_inward (the swing foot's outward side is away from the support foot).
    outward = 1.0 if stance_code == SUPPORT_RIGHT else -1.0
    reach = _reach(d, outward, step_max_m, step_inward_m)
    e_planned = float(swing[k_down, :2] @ d) + _extent(box, d)
    e_n = e_planned + reach
    growth = math.exp(omega * push.duration_s)
    tau = phase["t_end"] - t_end
    scale = mass * omega**2  # force on the CoM per metre of DCM error
    if push_height_m is not None:
        scale *= z_c / push_height_m  # ... of the push: its moment about the sole's edge
    ankle = max(-u0 * scale / (1.0 - 1.0 / growth), 0.0)
    step = (e_n - e_s) * math.exp(-omega * tau) - u0 * growth
    step_n = float(max(ankle, step * scale / (growth - 1.0)))
    u_end = u0 * growth + magnitude * (growth - 1.0) / scale
    dcm_down = e_s + u_end * math.exp(omega * tau)  # along d, at touch-down
    needed = max(dcm_down - e_planned, 0.0) if u_end > 0.0 else 0.0
    side = "left" if stance_code == SUPPORT_LEFT else "right"
    # Two steps: the DCM at the first touch-down that the second one still captures.
    after = _second_step(pattern, phase, stance, d, box, -outward, step_max_m, step_inward_m)
    two = step_n
    if after is not None:
        u_m = _two_step_room(e_s, e_n, after, omega, second_support_s)
        two = max(step_n, (u_m * math.exp(-omega * tau) - u0 * growth) * scale / (growth - 1.0))
    return PushBound(ankle_n=ankle, step_n=step_n, step_needed_m=needed, support=side,
                     two_steps_n=float(two))  # fmt: skip


def _two_step_room(
    e_s: float,
    e_n: float,
    after: tuple[float, float, float],
    omega: float,
    second_support_s: float | None,
) -> float:
    """``u_m``, the two steps' room [m].

    How far past the stance sole's edge ``e_s`` the DCM may be at the first touch-down
    for the second step to capture it (``after``: :func:`_second_step`'s).
    """
    t_double, t_single, e_2 = after
    t_single = t_single if second_support_s is None else second_support_s
    e_d, e_f = max(e_s, e_n), max(e_n, e_2)
    inner = (e_n - e_d + (e_f - e_n) * math.exp(-omega * t_single)) * math.exp(-omega * t_double)
    return e_d - e_s + inner


def _checked(
    pattern: Pattern, push: Push, push_height_m: float | None, second_support_s: float | None
) -> tuple[float, np.ndarray, dict[str, Any]]:
    """The push's magnitude [N], its horizontal direction and its single support.

    Raises:
        ConfigError: as :func:`push_bound` says, or a height or support time out of range.
    """
    force = np.asarray(push.force[:2], dtype=float)
    magnitude = float(np.hypot(*force))
    if magnitude == 0.0:
        raise ConfigError(f"push force={push.force}: a bound needs a horizontal direction")
    t0, t_end = push.start_s, push.start_s + push.duration_s
    phase = next(
        (p for p in pattern.phases if p["kind"] == "single" and p["t_start"] <= t0 < p["t_end"]),
        None,
    )
    if phase is None or t_end > phase["t_end"]:
        raise ConfigError(
            f"push start_s={t0:.3f}, duration_s={push.duration_s}: a bound needs a push "
            f"within one single support of the walk"
        )
    if push_height_m is not None and not push_height_m > 0.0:
        raise ConfigError(f"push_height_m={push_height_m} must be > 0 (above the sole)")
    if second_support_s is not None and not second_support_s >= 0.0:
        raise ConfigError(f"second_support_s={second_support_s} must be >= 0 [s]")
    return magnitude, force / magnitude, phase


def _reach(d: np.ndarray, outward: float, step_max_m: float, step_inward_m: float) -> float:
    """How far along ``d`` a landing may move (never less than 0).

    x within ±step_max, y step_max outward (``outward`` the sign of the landing foot's
    outside in y) and step_inward inward.
    """
    y_range = sorted((outward * step_max_m, -outward * step_inward_m))
    best = max(dx * d[0] + dy * d[1] for dx in (-step_max_m, step_max_m) for dy in y_range)
    return max(best, 0.0)


def _second_step(
    pattern: Pattern,
    phase: dict[str, Any],
    stance: np.ndarray,
    d: np.ndarray,
    box: np.ndarray,
    outward: float,
    step_max_m: float,
    step_inward_m: float,
) -> tuple[float, float, float] | None:
    """What follows the push's single support, for a second step.

    Returns the double support's and the next single support's durations [s], and how
    far along ``d`` the support foot's next sole reaches when it lands, moved by as much
    as the adjustment allows (``outward`` the sign of its outside in y) [m]; None if the
    walk plans no further single support.
    """
    phases = pattern.phases
    i = phases.index(phase)
    if i + 2 >= len(phases) or phases[i + 2]["kind"] != "single":
        return None
    double, single = phases[i + 1], phases[i + 2]
    k_land = min(int(np.searchsorted(pattern.t, single["t_end"])), len(pattern.t) - 1)
    e_2 = float(stance[k_land, :2] @ d) + _extent(box, d)
    return (
        double["t_end"] - double["t_start"],
        single["t_end"] - single["t_start"],
        e_2 + _reach(d, outward, step_max_m, step_inward_m),
    )
