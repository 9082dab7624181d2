"""A DCM stabilizer for a position-controlled biped: ZMP correction, online IK, foot damping.

Every 1 ms control tick, from a :class:`~ezr.control.records.SensorRecord` only:

1. **Estimate** CoM, DCM ``ξ = c + ċ/ω``, measured ZMP and contacts
   (:class:`~ezr.control.estimator.Estimator`).
2. **DCM feedback.** With the DCM error ``e = ξ - ξ_ref``, the corrected ZMP is
   ``p_d = p_ref + (1 + k/ω) e + k_i ∫e dt``, which makes ``ė = -k e`` on the pendulum
   ``ξ̇ = ω (ξ - p)``; ``p_d`` is then kept ``zmp_margin_m`` inside the support polygon of
   the planned support feet (at their estimated positions).
3. **CoM correction.** The position servos realize a ZMP through the CoM motion they are
   given: the CoM accelerates as the pendulum whose ZMP is ``p_d`` when
   ``Δc̈ = ω² ((ĉ - c_ref) - (p_d - p_ref))`` (``ĉ`` the estimated CoM), integrated every
   tick into the commanded CoM ``c_ref + Δc`` (``|Δc|`` at most ``max_com_offset_m``).
4. **Foot heights.** In double support the leg length difference follows the normal
   force difference the corrected ZMP asks for (foot force difference control, Kajita et
   al., IROS 2010); in single support the swing sole is held at its planned height above
   the support sole's plane (as the IMU and encoders see it) plus ``landing_clearance_m``.
5. **Online IK.** The CoM-based IK of the robot (the paper's heuristic on MARI-3, the
   generic leg IK elsewhere) is solved for ``c_ref + Δc`` and those feet every tick,
   warm-started from the previous tick's solution.
6. **Foot damping** (ibid.). The ankle F/T torque about each loaded sole's center is
   driven to the torque that puts its center of pressure on its share of ``p_d``:
   ``δθ̇ = (τ_measured - τ_desired) / D - δθ / T`` per ankle axis, added to the ankle
   roll and pitch joints.

The controller holds its own (nominal) model of the robot; it never reads the
simulator's state. Its internal signals are logged for the figures
(:meth:`DcmStabilizer.log`).
"""

from __future__ import annotations

import dataclasses
import math
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ezr.control.estimator import Estimator
from ezr.control.params import StabilizerParams
from ezr.control.records import Reference, SensorRecord
from ezr.errors import KinematicsError, SimulationError

if TYPE_CHECKING:
    import mujoco

__all__ = ["LOG_KEYS", "DcmStabilizer", "clamp_to_feet"]

_FloatArray = NDArray[np.float64]
_SUPPORT_LEFT, _SUPPORT_RIGHT = 1, 2
#: Time constant of the swing-height correction's return to zero after touch-down [s].
_LANDING_S = 0.02

#: The logged signals (arrays of :meth:`DcmStabilizer.log`), by name: shape per tick.
LOG_KEYS: dict[str, tuple[int, ...]] = {
    "dcm_ref": (2,),
    "dcm": (2,),
    "zmp_desired": (2,),
    "zmp_estimated": (2,),
    "com_estimated": (3,),
    "com_correction": (2,),
    "foot_height_offset": (2,),
    "ankle_offset": (2, 2),
    "ankle_torque": (2, 2),
    "contact": (2,),
}


def clamp_to_feet(
    point: _FloatArray, centers: _FloatArray, half: _FloatArray, feet: tuple[int, ...]
) -> _FloatArray:
    """The point of the feet's convex hull nearest ``point`` (itself when inside).

    Args:
        point: (2,) a point, world [m].
        centers: (2, 2) sole centers (left, right), world [m].
        half: (2,) half length and half width of the (level, forward-facing) soles,
            already shrunk by any margin [m].
        feet: the feet that support (indices 0 left, 1 right; one or two).

    One point per 1 ms tick: a small hull of its own (55 µs with two feet) rather than
    the simulation's vectorized Qhull polygons and signed distances
    (:mod:`ezr.sim.geometry`, 181 µs for one point; ``ezr.control`` does not import
    ``ezr.sim`` either).
    """
    if len(feet) == 1:
        c = centers[feet[0]]
        return np.clip(point, c - half, c + half)
    corners = np.array(
        [centers[f] + (sx * half[0], sy * half[1]) for f in feet
         for sx, sy in ((-1, -1), (1, -1), (1, 1), (-1, 1))]
    )  # fmt: skip
    hull = _hull(corners)
    inside = True
    n = hull.shape[0]
    for i in range(n):
        a, b = hull[i], hull[(i + 1) % n]
        if (b[0] - a[0]) * (point[1] - a[1]) - (b[1] - a[1]) * (point[0] - a[0]) < 0.0:
            inside = False
            break
    if inside:
        return np.array(point, dtype=float)
    best, best_d = point, math.inf
    for i in range(n):
        a, b = hull[i], hull[(i + 1) % n]
        ab = b - a
        s = float(np.clip(np.dot(point - a, ab) / max(np.dot(ab, ab), 1e-18), 0.0, 1.0))
        q = a + s * ab
        dist = float(np.hypot(*(point - q)))
        if dist < best_d:
            best, best_d = q, dist
    return np.array(best, dtype=float)


def _hull(points: _FloatArray) -> _FloatArray:
    """Convex hull, counter-clockwise (Andrew's monotone chain)."""
    pts = sorted(map(tuple, points))

    def cross(o: tuple[float, ...], a: tuple[float, ...], b: tuple[float, ...]) -> float:
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower: list[tuple[float, ...]] = []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(p)
    upper: list[tuple[float, ...]] = []
    for p in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(p)
    return np.array(lower[:-1] + upper[:-1])


class DcmStabilizer:
    """The DCM stabilizer (see the module docstring).

    Args:
        params: gains (``[stabilizer]``).
        robot: the robot's registry name (its IK, sole sites and ankle joints).
        model: the controller's model of the robot (the planning model, with the sensor
            sites); loaded from the package when omitted.
        com_height_m: the pendulum height ``z_c`` (the plan's CoM height above the soles)
            [m]; the reference's first CoM height when omitted.
    """

    def __init__(
        self,
        params: StabilizerParams,
        robot: str = "mari3",
        model: mujoco.MjModel | None = None,
        com_height_m: float | None = None,
    ) -> None:
        from ezr.robots.leg_ik import make_ik
        from ezr.robots.model import load_model
        from ezr.robots.registry import get_robot

        self.params = params
        self.name = "dcm"
        self.robot = get_robot(robot)
        self.model = load_model(scene=False, robot=robot) if model is None else model
        self.ik = make_ik(self.model, robot)
        self._com_height = com_height_m
        legs = self.robot.leg_joints
        # Leg joints, from the hip down: yaw, roll, pitch, knee, ankle pitch, ankle roll.
        self.ankle_joints = {side: (legs[side][5], legs[side][4]) for side in ("left", "right")}
        foot = self.model.geom_size[self.model.geom("left_foot_collision").id]
        self.foot_half = np.array([foot[0], foot[1]])
        self.gains = {k: float(v) for k, v in dataclasses.asdict(params).items() if k != "type"}

    # ------------------------------------------------------------------ set-up
    def start(self, reference: Reference) -> None:
        """Take the plan (at the control ticks) and reset every internal state."""
        ref = reference
        self.ref = ref
        n = ref.t.shape[0]
        self.dt = float(ref.t[1] - ref.t[0]) if n > 1 else 0.001
        sole_z = 0.5 * (ref.foot_left[0, 2] + ref.foot_right[0, 2])
        z_c = float(ref.com[0, 2] - sole_z) if self._com_height is None else self._com_height
        p = self.params
        self.estimator = Estimator(
            self.model,
            sole_sites=self.robot.sole_sites,
            ankle_joints=self.ankle_joints,
            com_height_m=z_c,
            gravity=ref.gravity,
            dt=self.dt,
            observer_bandwidth_hz=p.observer_bandwidth_hz,
            contact_ratio=p.contact_ratio,
        )
        self.estimator.reset(ref.foot_left[0], ref.foot_right[0])
        self.omega = self.estimator.omega
        names = list(ref.joint_names)
        self.ankle_col = np.array(
            [[names.index(self.ankle_joints[s][j]) for j in range(2)] for s in ("left", "right")]
        )
        self.dcm_ref = ref.com[:, :2] + ref.com_vel[:, :2] / self.omega
        self.shrunk = np.maximum(self.foot_half - p.zmp_margin_m, 1e-3)
        self.z_diff = 0.0
        self.swing_dz = 0.0
        self.delta_c = np.zeros(2)
        self.delta_v = np.zeros(2)
        self.integral = np.zeros(2)
        self.ankle = np.zeros((2, 2))  # per foot: rotation about world x, y [rad]
        self.q_last = np.asarray(ref.q[0], dtype=float).copy()
        self.base_last: _FloatArray | None = None
        self._log = {k: np.full((n, *shape), np.nan) for k, shape in LOG_KEYS.items()}

    def log(self, n: int | None = None) -> dict[str, _FloatArray]:
        """The internal signals of the first ``n`` ticks (all when omitted), by name."""
        return {k: v[:n].copy() for k, v in self._log.items()}

    # ------------------------------------------------------------------ the tick
    def __call__(self, k: int, record: SensorRecord, ctrl: _FloatArray) -> None:
        """Overwrite the tick's joint targets with the stabilized ones.

        ``ctrl`` is the (nj,) planned joint targets of tick ``k`` in the reference's
        column order [rad].
        """
        p, ref, dt, om = self.params, self.ref, self.dt, self.omega
        est = self.estimator.update(record)
        support = int(ref.support[k])
        feet = (0,) if support == _SUPPORT_LEFT else (1,) if support == _SUPPORT_RIGHT else (0, 1)

        # DCM feedback → corrected ZMP inside the support polygon.
        error = est.dcm - self.dcm_ref[k]
        zmp_ref = ref.zmp[k]
        desired = zmp_ref + (1.0 + p.dcm_gain_per_s / om) * error
        desired += p.dcm_integral_gain_per_s * self.integral
        centers = est.sole[:, :2]
        clamped = clamp_to_feet(desired, centers, self.shrunk, feet)
        if np.array_equal(clamped, desired):  # no wind-up while saturated
            self.integral += error * dt
        desired = clamped

        # CoM correction: the pendulum whose ZMP is the corrected one.
        dp = desired - zmp_ref
        deviation = est.com[:2] - ref.com[k, :2]  # measured, not the commanded Δc
        self.delta_v += om * om * (deviation - dp) * dt
        self.delta_c += self.delta_v * dt
        limit = p.max_com_offset_m
        norm = math.hypot(*self.delta_c)
        if norm > limit:
            self.delta_c *= limit / norm
            self.delta_v[:] = 0.0

        # Foot heights: in double support the legs share the load as the corrected ZMP
        # asks (foot force difference control); in single support the swing sole keeps
        # its planned height above the support sole's plane (IMU and encoders).
        soles = np.array([ref.foot_left[k], ref.foot_right[k]])  # left, right
        fz = est.normal_force
        if len(feet) == 2:
            axis = centers[0] - centers[1]
            share = float(np.clip(np.dot(desired - centers[1], axis) / np.dot(axis, axis), 0, 1))
            total = fz[0] + fz[1]
            wanted = (2.0 * share - 1.0) * total  # f_left - f_right wanted
            rate = p.force_gain_m_per_ns * (wanted - (fz[0] - fz[1]))
        else:
            rate = 0.0
        self.z_diff += (rate - self.z_diff / p.force_recovery_s) * dt
        self.z_diff = float(np.clip(self.z_diff, -p.max_height_offset_m, p.max_height_offset_m))
        soles[0, 2] -= 0.5 * self.z_diff
        soles[1, 2] += 0.5 * self.z_diff
        if len(feet) == 1:
            stance = feet[0]
            swing = 1 - stance
            planned = soles[swing, 2] - soles[stance, 2]
            measured = est.sole[swing, 2] - est.sole[stance, 2] - self.swing_dz
            planned += p.landing_clearance_m
            self.swing_dz += p.swing_gain_per_s * dt * (planned - measured - self.swing_dz)
            self.swing_dz = float(np.clip(self.swing_dz, -p.max_height_offset_m,
                                          p.max_height_offset_m))  # fmt: skip
            soles[swing, 2] += self.swing_dz
        else:  # the foot that swung comes down on the floor within a few ticks
            self.swing_dz -= self.swing_dz / _LANDING_S * dt

        # Online IK for the corrected CoM and the feet.
        com = ref.com[k].copy()
        com[:2] += self.delta_c
        try:
            q, base = self.ik.solve_sample(com, soles[0], soles[1], self.q_last, self.base_last)
        except KinematicsError as exc:
            raise SimulationError(f"DCM stabilizer at t={ref.t[k]:.3f} s: {exc}") from None
        self.q_last, self.base_last = q, base
        ctrl[:] = q

        # Foot damping on the loaded feet.
        torque = np.full((2, 2), np.nan)
        for i in range(2):
            if est.contact[i] and i in feet:
                center = centers[i]
                if len(feet) == 2:  # each foot takes the correction's shift
                    target = np.clip(center + dp, center - self.shrunk, center + self.shrunk)
                else:
                    target = desired
                fz = est.normal_force[i]
                # Floor torque about the sole center, τ = (y f_z, -x f_z) of the CoP offset.
                cop = est.foot_cop[i] - center
                tgt = target - center
                tau = np.array([cop[1] * fz, -cop[0] * fz])
                tau_d = np.array([tgt[1] * fz, -tgt[0] * fz])
                torque[i] = tau
                rate = (tau - tau_d) / p.ankle_damping_nms_per_rad
            else:
                rate = np.zeros(2)
            self.ankle[i] += (rate - self.ankle[i] / p.ankle_recovery_s) * dt
            np.clip(self.ankle[i], -p.max_ankle_offset_rad, p.max_ankle_offset_rad, self.ankle[i])
            # World rotation (x, y) → ankle (roll, pitch) joint offsets.
            axes = est.ankle_axes[i]
            try:
                offsets = np.linalg.solve(axes, self.ankle[i])
            except np.linalg.LinAlgError:
                offsets = np.zeros(2)
            ctrl[self.ankle_col[i]] += offsets

        log = self._log
        log["dcm_ref"][k] = self.dcm_ref[k]
        log["dcm"][k] = est.dcm
        log["zmp_desired"][k] = desired
        log["zmp_estimated"][k] = est.zmp
        log["com_estimated"][k] = est.com
        log["com_correction"][k] = self.delta_c
        log["foot_height_offset"][k] = (
            soles[0, 2] - ref.foot_left[k, 2],
            soles[1, 2] - ref.foot_right[k, 2],
        )
        log["ankle_offset"][k] = self.ankle
        log["ankle_torque"][k] = torque
        log["contact"][k] = est.contact
