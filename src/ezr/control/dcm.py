"""A DCM stabilizer for a position-controlled biped: ZMP correction, online IK, foot damping.

Every 1 ms control tick, from a :class:`~ezr.control.records.SensorRecord` only:

1. **Estimate** CoM, DCM ``ξ = c + ċ/ω``, measured ZMP and contacts
   (:class:`~ezr.control.estimator.Estimator`).
2. **Footstep adjustment** (:func:`ezr.control.step_kernel.step_adjust`). In single support,
   with ``t`` left to touch-down, a DCM error ``e`` becomes ``e e^{ωt}`` at touch-down
   less what the ankles take, ``s r (e^{ωt} - 1)`` with the ZMP held a share ``s`` of the
   room ``r`` from the planned ZMP to the sole's edge. What is left past a dead band
   moves the landing foot by ``Δ = excess / β`` (``β``: the share of a ZMP step the DCM
   has taken at touch-down when the ZMP ramps over to the new foot through the next
   double support, or through a walking step's when the next is longer: the walk's last
   double support has the time to leave the rest to the ankles, and over its 1.5 s
   ramp, ``β`` 0.16, a 6-9 cm error had sent the last step 18 cm back and the feet slid
   apart), within ``step_max_m`` (``step_inward_m`` toward the support foot),
   low-pass filtered and fixed ``step_freeze_s`` before touch-down; the swing foot goes
   there by a minimum-jerk path re-planned every tick. The rest of the plan is shifted
   with it: the ZMP by the step (ramped over the double support), the DCM by the offset
   that agrees with that ZMP (``ξ̇ = ω (ξ - p)``, stable solution) and the CoM by
   ``ċ = ω (ξ - c)``; the feedback below tracks the shifted plan. A DCM error the ankles
   absorb moves nothing (the shifted plan is the plan, to the bit). An error toward the
   support foot's outside, which no landing can take, holds the single support longer
   instead (:mod:`ezr.control.step_timing`).
3. **DCM feedback.** With the DCM error ``e = ξ - ξ_ref``, the corrected ZMP is
   ``p_d = p_ref + (1 + k/ω) e + k_i ∫e dt``, which makes ``ė = -k e`` on the pendulum
   ``ξ̇ = ω (ξ - p)``; ``p_d`` is then kept ``zmp_margin_m`` inside the support polygon of
   the planned support feet, at their estimated positions and headings (a robot that
   spun on a corner of a sole stands on turned feet).
4. **CoM correction.** The position servos realize a ZMP through the CoM motion they are
   given: the CoM accelerates as the pendulum whose ZMP is ``p_d`` when
   ``Δc̈ = ω² ((ĉ - c_ref) - (p_d - p_ref))`` (``ĉ`` the estimated CoM), integrated every
   tick into the commanded CoM ``c_ref + Δc`` (``|Δc|`` at most ``max_com_offset_m``).
5. **Foot heights.** In double support the leg length difference follows the normal
   force difference the corrected ZMP asks for (foot force difference control, Kajita et
   al., IROS 2010); in single support the swing sole is held at its planned height above
   the support sole's plane (as the IMU and encoders see it) plus the landing clearance
   (``landing_clearance_m``, shared out by a short double support: :func:`landing_clearance`);
   in the double support that follows, the foot that swung is let down by that offset
   over a few ticks (time constant 20 ms, at most ``landing_speed_mps``: a foot held up
   1 cm against a push's roll is already on the floor, and letting it down at once
   pushes the robot off it).
6. **Online IK.** The CoM-based IK of the robot (the paper's heuristic on MARI-3, the
   generic leg IK elsewhere) is solved for ``c_ref + Δc`` and those feet every tick,
   warm-started from the previous tick's solution; with ``feedforward`` the targets are
   moved ahead by the servo lag the plan's joint torques cause
   (:mod:`ezr.control.feedforward`). Corrections past the legs' reach are scaled back
   toward the plan until they solve (the logged ``reach_scale``). The headings are the
   plan's; with ``heading_max_rad`` > 0 the swing foot is turned back by the pelvis's
   heading error at lift-off (:mod:`ezr.control.heading`).
7. **Foot damping** (ibid.). The ankle F/T torque about each loaded sole's center is
   driven to the torque that puts its center of pressure on its share of ``p_d``:
   ``δθ̇ = (τ_measured - τ_desired) / D - δθ / T`` per ankle axis (``D`` times
   ``double_support_damping_scale`` in double support), added to the ankle roll and
   pitch joints. A foot off the floor is turned level instead, ``δθ̇ = -k θ`` with ``θ``
   its sole's tilt as the IMU and encoders see it (``swing_level_gain_per_s``): when a
   push rolls the support foot onto an edge the robot turns with it, and the swing foot
   would come down on its own edge.
8. **Soft servos** (:mod:`ezr.control.soft_servos`, off unless a robot turns them on).

The controller holds its own (nominal) model of the robot; it never reads the simulator's
state. Its internal signals are logged for the figures (:meth:`DcmStabilizer.log`).
"""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ezr.control.calibration import RAMP_S, ComCalibration
from ezr.control.estimator import Estimator
from ezr.control.feedback_kernel import (
    S_DELTA_C,
    S_SIZE,
    DampingGains,
    FeedbackGains,
)
from ezr.control.heading import HeadingKeeper
from ezr.control.phases import CLEARANCE_FULL_DS_S, landing_clearance, phase_timing, phases
from ezr.control.plan_arrays import PlanArrays
from ezr.control.plan_dynamics import OffsetAcceleration, PlanDynamics
from ezr.control.reach import solve_within_reach
from ezr.control.records import Reference, SensorRecord
from ezr.control.soft_servos import load_split_on, soft_servo_corrections
from ezr.control.stabilizer_log import LOG_KEYS, LOG_WIDTH, split_log
from ezr.control.step_kernel import T_FOOT, T_SIZE, T_SUPPORT, StepGains
from ezr.control.step_timing import StepHold, hold_reference
from ezr.control.tick_kernel import adjust_and_feedback, damp_feet
from ezr.params.loop import StabilizerParams
from ezr.planning.frames import quat_yaw
from ezr.planning.support_polygon import clamp_to_feet

if TYPE_CHECKING:
    import mujoco

__all__ = ["CLEARANCE_FULL_DS_S", "LOG_KEYS", "DcmStabilizer", "clamp_to_feet",
           "landing_clearance", "phase_timing"]  # fmt: skip

_FloatArray = NDArray[np.float64]
#: Time constant of the swing-height correction's return to zero after touch-down [s].
_LANDING_S = 0.02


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
        # Plain numbers and flags; the run's meta writes them as floats and bools.
        self.gains = {k: v for k, v in dataclasses.asdict(params).items() if k != "type"}

    # ------------------------------------------------------------------ set-up
    def start(self, reference: Reference) -> None:
        """Take the plan (at the control ticks) and reset every internal state."""
        ref = reference
        self.ref = ref
        n = ref.t.shape[0]
        self.dt = float(ref.t[1] - ref.t[0]) if n > 1 else 0.001
        self._start_estimator(ref)
        self.omega = self.estimator.omega
        names = list(ref.joint_names)
        self.ankle_col = np.array(
            [names.index(self.ankle_joints[s][j]) for s in ("left", "right") for j in range(2)],
            dtype=np.int64,
        )  # left roll, pitch, right roll, pitch
        self.dcm_ref = ref.com[:, :2] + ref.com_vel[:, :2] / self.omega
        self.shrunk = np.maximum(self.foot_half - self.params.zmp_margin_m, 1e-3)
        self._reset_feedback()
        self._reset_step_adjustment(ref)
        self._hold = StepHold(self.params, self.dt, self.omega) if self.params.step_hold_s else None
        self.holds: list[tuple[int, int]] = []  # (first tick held, ticks): what a replanner follows
        self._pelvis_yaw = 0.0
        self._heading = (HeadingKeeper(ref, self.params.heading_max_rad)
                         if self.params.heading_max_rad > 0.0 else None)  # fmt: skip
        self._feedforward: _FloatArray | None = None
        dynamics = None
        if self.params.feedforward or load_split_on(self.params):
            from ezr.control.feedforward import inverse_dynamics, servo_offsets

            dynamics = inverse_dynamics(self.model, ref, self.robot.sole_sites)
            self._feedforward = servo_offsets(dynamics, ref) if self.params.feedforward else None
        self._pelvis, self._load_split = soft_servo_corrections(ref, self.robot, self.params,
                                                                self.model, dynamics)  # fmt: skip
        self._dynamics = PlanDynamics(ref, self.robot.sole_sites, self._feedforward,
                                      self._load_split)  # fmt: skip
        self._calibration, self._torque_model = None, self.model
        if self.params.com_calibration_s > 0.0:
            z_c = ref.gravity / self.omega**2
            self._calibration = ComCalibration(ref, self.params.com_calibration_s, z_c)
        self.q_last = np.asarray(ref.q[0], dtype=float).copy()
        self.base_last: _FloatArray | None = None
        # One row per tick, the LOG_KEYS signals flattened side by side: a tick's logging
        # is one copy into it (a dozen row assignments cost ~10 µs, a tenth of the tick).
        self._log = np.full((n, LOG_WIDTH), np.nan)
        self._heights = np.zeros(2)
        self._reach = np.ones(1)  # the share of the corrections the legs reach this tick

    def _start_estimator(self, ref: Reference) -> None:
        """The estimator for the plan's pendulum height, at rest on the plan's first feet."""
        sole_z = 0.5 * (ref.foot_left[0, 2] + ref.foot_right[0, 2])
        z_c = float(ref.com[0, 2] - sole_z) if self._com_height is None else self._com_height
        self.estimator = Estimator(
            self.model,
            sole_sites=self.robot.sole_sites,
            ankle_joints=self.ankle_joints,
            com_height_m=z_c,
            gravity=ref.gravity,
            dt=self.dt,
            observer_bandwidth_hz=self.params.observer_bandwidth_hz,
            contact_ratio=self.params.contact_ratio,
            sole_half_m=(float(self.foot_half[0]), float(self.foot_half[1])),
            external_force_s=self.params.external_force_s,
            attitude_filter_s=self.params.attitude_filter_s,
        )
        self.estimator.reset(ref.foot_left[0], ref.foot_right[0])
        self._com_offset_acc = OffsetAcceleration(ref, self.dt)

    def _reset_feedback(self) -> None:
        """The feedback's and foot damping's gains and zeroed states."""
        p = self.params
        # feedback_kernel.S_*: ∫e, Δc, Δċ, leg length difference, swing Δz, its foot.
        self.state = np.zeros(S_SIZE)
        self.ankle = np.zeros((2, 2))  # per foot: rotation about world x, y [rad]
        self._desired = np.zeros(2)
        self._com = np.zeros(3)
        self._soles = np.zeros((2, 3))
        self._torque = np.zeros((2, 2))
        self._feedback_gains = FeedbackGains(*map(float, (
            p.dcm_gain_per_s, p.dcm_integral_gain_per_s, p.max_com_offset_m,
            p.force_gain_m_per_ns, p.force_recovery_s, p.max_height_offset_m,
            p.swing_gain_per_s, self.dt, self.omega, _LANDING_S, p.landing_speed_mps,
        ))).group()  # fmt: skip
        self._damping_gains = DampingGains(*map(float, (
            p.ankle_damping_nms_per_rad, p.ankle_recovery_s, p.max_ankle_offset_rad, self.dt,
            p.double_support_damping_scale, p.swing_level_gain_per_s,
        ))).group()  # fmt: skip

    def _reset_step_adjustment(self, ref: Reference) -> None:
        """The footstep adjustment's timing, gains, zeroed state and unshifted plan."""
        p = self.params
        self._timing = phase_timing(ref.support, self.dt)
        self._clearance = landing_clearance(self._timing, p.landing_clearance_m)
        # A step's share at touch-down is counted over a walking double support at most
        # (one between two single supports); the walk's last is longer (1.5 s here).
        runs = phases(np.asarray(ref.support))
        walking = [(b - a) * self.dt for i, (a, b) in enumerate(runs)
                   if ref.support[a] == 0 and 0 < i < len(runs) - 1]  # fmt: skip
        ds_cap = max(walking, default=np.inf)
        self._step_gains = StepGains(*map(float, (
            self.omega, self.dt, p.step_max_m, p.step_inward_limit_m,
            p.step_deadband_m, p.step_ankle_share, p.step_freeze_s, p.step_filter_s, ds_cap,
            p.landing_follow, p.landing_return,
        ))).group()  # fmt: skip
        self.step_state = np.zeros(T_SIZE)  # step_kernel.T_*
        self.step_state[T_SUPPORT] = -1.0
        plan = PlanArrays(self.dcm_ref, ref.zmp, ref.com, ref.foot_left, ref.foot_right)
        self._plan = plan.table()
        # The plan as the footstep adjustments have shifted it, filled tick by tick.
        self._shifted = plan.table()
        shifted = self._shifted
        self.plan_dcm, self.plan_zmp, self.plan_com = shifted["dcm"], shifted["zmp"], shifted["com"]
        self.plan_left, self.plan_right = shifted["foot_left"], shifted["foot_right"]

    def replan(self, k0: int, stop: int | None = None, retimed: bool = False) -> None:
        """Take a plan whose ticks ``k0`` to ``stop`` were replaced in the reference's arrays.

        The reference's arrays (``q``, ``com``, ``com_vel``, ``zmp``, the feet, the
        pelvis, ``yaw``) have been overwritten from tick ``k0`` on by a plan that starts
        from the estimated state and the landed feet (:mod:`ezr.control.replan`); the
        support sequence is the same. The tables derived from them are refreshed from
        ``k0`` on; the estimator and the feedback keep their state, and the footstep
        adjustment's offsets are cleared (the new plan starts from where the feet are).
        ``retimed``: the support sequence changed (a step timing hold,
        :mod:`ezr.control.step_timing`): the phase timing is refreshed, the offsets kept.
        """
        ref = self.ref
        stop = ref.t.shape[0] if stop is None else stop
        rows = slice(k0, stop)
        self.dcm_ref[rows] = ref.com[rows, :2] + ref.com_vel[rows, :2] / self.omega
        fresh = PlanArrays(self.dcm_ref[rows], ref.zmp[rows], ref.com[rows], ref.foot_left[rows],
                           ref.foot_right[rows]).table()  # fmt: skip
        self._plan[rows] = fresh
        self._shifted[rows] = fresh
        if retimed:
            self._timing = phase_timing(ref.support, self.dt)
            self._clearance = landing_clearance(self._timing, self.params.landing_clearance_m)
        else:  # every offset and the landing in progress start over (not the support code)
            self.step_state[:T_SUPPORT] = 0.0
            self.step_state[T_SUPPORT + 1 :] = 0.0
        # The derivatives of the new rows alone (across k0 the reference may jump a little:
        # differenced, the jump was a kick of the feed-forward torques at every touch-down).
        self._com_offset_acc.schedule(k0, stop)
        self._refresh_dynamics(k0, stop)

    def _refresh_dynamics(self, k0: int, stop: int, ramp: int = 0) -> None:
        """The feed-forward torques and the load split's rows of ticks ``k0`` to ``stop``.

        From the plan's inverse dynamics on the controller's model (:attr:`model`, or
        its calibrated copy once the CoM calibration has measured its offset), computed
        as the ticks come (:class:`~ezr.control.plan_dynamics.PlanDynamics`); the new
        torques taken over ``ramp`` ticks from the old.
        """
        self._dynamics.schedule(k0, stop, self._torque_model, ramp)

    def log(self, n: int | None = None) -> dict[str, _FloatArray]:
        """The internal signals of the first ``n`` ticks (all when omitted), by name."""
        return split_log(self._log[:n])

    # ------------------------------------------------------------------ the tick
    def _solve(
        self, k: int, com: _FloatArray, soles: _FloatArray
    ) -> tuple[_FloatArray, _FloatArray]:
        """The online IK of tick ``k``, corrections scaled back to what the legs reach.

        :func:`ezr.control.reach.solve_within_reach`, with the heading targets of
        :mod:`ezr.control.heading` (the plan's without heading keeping).

        Raises:
            SimulationError: not even the moved plan solves from the last tick's posture.
        """
        yaw: _FloatArray | None = None
        if self._heading is not None:
            est = self.estimator.estimate
            error = est.dcm - self.plan_dcm[k]
            recovering = float(np.hypot(error[0], error[1])) > self.params.step_deadband_m
            yaw = self._heading(k, self._pelvis_yaw, recovering)
        elif self.ref.yaw is not None:
            yaw = self.ref.yaw[k]
        normal = self.estimator.estimate.normal_force
        return solve_within_reach(self.ik, self.ref, k, com, soles, yaw, normal, self.q_last,
                                  self.base_last, self._reach)  # fmt: skip

    def __call__(self, k: int, record: SensorRecord, ctrl: _FloatArray) -> None:
        """Overwrite the tick's joint targets with the stabilized ones.

        ``ctrl`` is the (nj,) planned joint targets of tick ``k`` in the reference's
        column order [rad]. Steps 2-5 and 7 are compiled (:mod:`ezr.control.step_kernel`,
        :mod:`ezr.control.feedback_kernel`), called in two kernels
        (:mod:`ezr.control.tick_kernel`).
        """
        ref = self.ref
        est = self.estimator.update(record, self._com_offset_acc(k))
        if self._calibration is not None and self._calibration(k, est):
            root = self.estimator.data.xmat[int(self.model.jnt_bodyid[0])]
            self._torque_model = self._calibration.calibrated(self.model, root)
            self._refresh_dynamics(k + 1, ref.t.shape[0], round(RAMP_S / self.dt))
        self._dynamics(k)
        if self._heading is not None:  # the IMU's heading, for heading keeping only
            self._pelvis_yaw = float(quat_yaw(*record.imu_quat))
        support = int(ref.support[k])
        desired, com, soles, torque = self._desired, self._com, self._soles, self._torque
        plan_dcm, plan_zmp = self.plan_dcm, self.plan_zmp
        adjust_and_feedback(k, support, est.group, self._plan, self._timing, self.shrunk,
                            self._step_gains, self.step_state, self._shifted,
                            self._feedback_gains, self._clearance, self.state, desired, com,
                            soles)  # fmt: skip
        q, base = self._solve(k, com, soles)
        self.q_last, self.base_last = q, base
        ctrl[:] = q
        damp_feet(k, support, est.group, desired, plan_zmp, self.shrunk, self._damping_gains,
                  self.ankle, self.ankle_col, ctrl, torque)  # fmt: skip
        if self._feedforward is not None:
            ctrl += self._feedforward[k]
        if self._pelvis is not None:
            self._pelvis(support, self.estimator.attitude.quat, ctrl)
        if self._load_split is not None:
            self._load_split(k, ref, desired, est.sole, est.normal_force, ctrl)
        heading = 0.0 if ref.yaw is None or support == 0 else float(ref.yaw[k, support])
        if self._hold is not None and self._hold(k, support, self._timing[k], est, plan_dcm[k],
                                                 plan_zmp[k], self.shrunk, heading):  # fmt: skip
            hold_reference(ref, k + 1, self._hold.ticks, self.omega)
            self.holds.append((k + 1, self._hold.ticks))
            self.replan(k + 1, retimed=True)

        heights = self._heights  # the log row, in LOG_KEYS order:
        heights[0] = soles[0, 2] - ref.foot_left[k, 2]
        heights[1] = soles[1, 2] - ref.foot_right[k, 2]
        np.concatenate(
            (
                plan_dcm[k],
                est.dcm,
                desired,
                est.zmp,
                est.com,
                self.state[S_DELTA_C : S_DELTA_C + 2],
                heights,
                self.ankle.ravel(),
                torque.ravel(),
                est.contact,
                self.step_state[T_FOOT : T_FOOT + 4],
                self._reach,
                self.plan_com[k, :2],
            ),
            out=self._log[k],
        )
