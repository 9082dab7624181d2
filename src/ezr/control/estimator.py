"""State estimation from the robot's sensors: CoM, its velocity, the DCM, ZMP and contacts.

Everything comes from a :class:`~ezr.control.records.SensorRecord` and the controller's
own (nominal, planning) model of the robot:

1. **Posture.** The encoders and the IMU orientation (as it is, or through a
   complementary filter with the gyro: :class:`AttitudeFilter`) set the controller's
   copy of the model with the pelvis at the origin; its forward kinematics gives, relative to the
   pelvis, the CoM, the soles and the F/T sensors.
2. **Contact.** A foot is in contact while the floor's normal force on it, from its
   ankle F/T sensor, exceeds ``contact_ratio`` of the robot's weight.
3. **Where the robot is (leg odometry).** A foot in contact is assumed to keep one point
   of its sole where it is on the floor (its *anchor*); the pelvis is placed so that the
   loaded feet's points sit on their anchors (weighted by their normal forces). The
   point is the sole's center when the foot touches down and then its center of
   pressure, while the foot carries more than :data:`PIVOT_SHARE` of the weight: a foot
   that rolls onto its toe or pivots on a corner turns about the point where the floor
   pushes, and its center moves (a foot on its corner after a push spun 25° about it
   and moved its center 5 cm). A foot's anchor is set when it
   touches down, from the pelvis position the other foot gives (on that tick it takes no
   weight: its old anchor is where it lifted off). While both feet are loaded, the
   anchor of the one that carries less follows the pelvis the other gives: a lightly
   loaded foot is the one that slides (a landing foot settling, a rear foot unloading, a
   swing foot whose inertia the F/T sensor reads as a contact). The walk's first anchors
   are the plan's first foot positions (where the robot is put down).
4. **ZMP.** The floor's wrench on each foot is the F/T wrench negated, less the foot's own
   weight below the sensor; the ZMP is the point of the floor plane where the summed
   wrench of the feet in contact has no horizontal moment.
5. **CoM velocity.** A Luenberger observer of ``c̈ = a``, driven by the CoM's measured
   horizontal acceleration ``a`` and corrected by the kinematic CoM, with both error
   poles at ``observer_bandwidth_hz``; the DCM is ``c + ċ/ω``. ``a`` is the floor's
   horizontal force on the loaded feet (their F/T sensors) over the mass, plus the
   acceleration of an external force: what the IMU's accelerometer reads beyond the
   floor's force (its specific force turned into world axes, the pelvis's acceleration,
   plus the CoM's relative to the pelvis that the controller's plan gives), low-pass
   filtered with ``external_force_s``. The F/T sensors give the CoM's acceleration as
   it is, the accelerometer only the pelvis's (which shakes on the legs: at a swing
   foot's lift-off the observer's velocity swung ±0.4 m/s on it alone); the
   accelerometer sees what the F/T sensors do not: a push, and a flight (in which it
   reads no horizontal acceleration, and the pelvis is placed under the CoM the
   observer predicts, no foot being on the floor to anchor it).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ezr.control.estimator_groups import (
    ESTIMATE_DTYPE,
    MODEL_DTYPE,
    SENSORS_DTYPE,
    STATE_DTYPE,
)
from ezr.control.estimator_kernel import estimate
from ezr.control.groups import field_views, new_group
from ezr.control.records import SensorRecord

if TYPE_CHECKING:
    import mujoco

__all__ = ["PIVOT_SHARE", "AttitudeFilter", "Estimate", "Estimator"]

_FloatArray = NDArray[np.float64]
#: A foot's anchor moves to its center of pressure while it carries more than this share
#: of the robot's weight (the CoP of a lighter foot, a landing or lifting one, is its F/T
#: sensor's noise and the foot's inertia as much as a contact).
PIVOT_SHARE = 0.5
_SIDES = ("left", "right")


class Estimate:
    """The estimator's output at one tick (arrays updated in place, tick after tick).

    The arrays view the fields of one record array, :attr:`group`
    (:data:`~ezr.control.estimator_groups.ESTIMATE_DTYPE`), which the compiled kernel
    writes.

    Attributes:
        com: (3,) CoM, world [m].
        com_kinematic: (3,) CoM from the posture and leg odometry alone [m].
        com_vel: (2,) horizontal CoM velocity [m/s].
        dcm: (2,) divergent component of motion ``c + ċ/ω`` [m].
        zmp: (2,) measured ZMP, world [m]; NaN when no foot is in contact.
        contact: (2,) left, right foot in contact.
        normal_force: (2,) the floor's normal force on each foot [N].
        foot_cop: (2, 2) each foot's center of pressure, world [m] (NaN without contact).
        sole: (2, 3) sole centers, world [m].
        ankle_axes: (2, 2, 2) per foot the world x, y components (rows) of its ankle roll
            and pitch joint axes (columns).
        sole_tilt: (2, 2) per foot its sole's rotation about world x and y [rad].
        sole_yaw: (2,) per foot its sole's heading, from +x toward +y [rad].
        pelvis: (3,) pelvis position, world [m].
    """

    def __init__(self) -> None:
        self.group = new_group(ESTIMATE_DTYPE, contact=True)
        views = field_views(self.group)
        self.com = views["com"]
        self.com_kinematic = views["com_kinematic"]
        self.com_vel = views["com_vel"]
        self.dcm = views["dcm"]
        self.zmp = views["zmp"]
        self.contact = views["contact"]
        self.normal_force = views["normal_force"]
        self.foot_cop = views["foot_cop"]
        self.sole = views["sole"]
        self.ankle_axes = views["ankle_axes"]
        self.sole_tilt = views["sole_tilt"]
        self.sole_yaw = views["sole_yaw"]
        self.pelvis = views["pelvis"]


class AttitudeFilter:
    """The pelvis's orientation: the IMU's, or its gyro's integral pulled toward it.

    With a time constant ``tau_s`` = τ > 0, a complementary filter: each tick the last
    orientation is turned by the gyro's body-frame rate over the tick, then moved
    ``dt/τ`` of the way to the IMU's quaternion (normalized linear interpolation). The
    quaternion's white noise of σ per component is left at about ``σ·sqrt(dt/2τ)``
    (a 30th at 1 ms and 0.5 s); the gyro's noise adds its integral over about τ, its bias
    ``τ`` times the bias. With τ = 0 the IMU's quaternion is used as it is.

    Args:
        dt: the control period [s].
        tau_s: the filter's time constant [s]; 0 turns it off.

    Attributes:
        quat: (4,) the filtered orientation, w x y z, world.
        started: whether a first quaternion has been taken (the filter starts from it).
    """

    def __init__(self, dt: float, tau_s: float) -> None:
        self.share = min(dt / tau_s, 1.0) if tau_s > 0.0 else 1.0
        self.half_dt = 0.5 * dt
        self.quat = np.array([1.0, 0.0, 0.0, 0.0])
        self.started = False

    def update(self, imu_quat: _FloatArray, gyro: _FloatArray) -> _FloatArray:
        """The orientation after one tick's readings (the :attr:`quat` array, updated)."""
        q = self.quat
        if self.share >= 1.0 or not self.started:
            q[:] = imu_quat
            self.started = True
            return q
        w, x, y, z = (float(v) for v in q)
        gx, gy, gz = (self.half_dt * float(v) for v in gyro)
        # q ⊗ (1, ω dt/2): the body-frame rate's first-order turn.
        w, x, y, z = (w - x * gx - y * gy - z * gz, x + w * gx + y * gz - z * gy,
                      y + w * gy + z * gx - x * gz, z + w * gz + x * gy - y * gx)  # fmt: skip
        mw, mx, my, mz = (float(v) for v in imu_quat)
        if w * mw + x * mx + y * my + z * mz < 0.0:  # the same rotation, the nearer sign
            mw, mx, my, mz = -mw, -mx, -my, -mz
        a = self.share
        w, x, y, z = w + a * (mw - w), x + a * (mx - x), y + a * (my - y), z + a * (mz - z)
        norm = math.sqrt(w * w + x * x + y * y + z * z)
        q[0], q[1], q[2], q[3] = w / norm, x / norm, y / norm, z / norm
        return q


class Estimator:
    """CoM, DCM, ZMP and contact state from encoders, the IMU and the ankle F/T sensors.

    Args:
        model: the controller's model of the robot (the planning model, bare: no floor);
            it must carry the sensors' sites (:mod:`ezr.robots.sensors`).
        sole_sites: per side, the sole center site.
        ankle_joints: per side, the (roll, pitch) ankle joints.
        com_height_m: the pendulum's height ``z_c`` above the floor (the plan's) [m].
        gravity: g [m/s²].
        dt: control period [s].
        observer_bandwidth_hz: the velocity observer's bandwidth [Hz].
        contact_ratio: contact threshold as a share of the weight.
        sole_half_m: the soles' half length and half width (the anchored point stays on
            the sole) [m].
        external_force_s: time constant of the external force's estimate [s]; 0: the
            accelerometer alone drives the observer.
        attitude_filter_s: the pelvis orientation's complementary filter
            (:class:`AttitudeFilter`) [s]; 0: the IMU's quaternion as it is.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        *,
        sole_sites: dict[str, str],
        ankle_joints: dict[str, tuple[str, str]],
        com_height_m: float,
        gravity: float,
        dt: float,
        observer_bandwidth_hz: float,
        contact_ratio: float,
        sole_half_m: tuple[float, float],
        external_force_s: float,
        attitude_filter_s: float = 0.0,
    ) -> None:
        import mujoco

        from ezr.robots.sensors import FT_SITES, IMU_SITE

        self.model = model
        self.data = mujoco.MjData(model)
        self._kinematics = mujoco.mj_kinematics
        self._com_pos = mujoco.mj_comPos
        self.dt = float(dt)
        self.omega = math.sqrt(gravity / com_height_m)
        self.gravity = float(gravity)
        self.mass = float(mujoco.mj_getTotalmass(model))
        self.contact_force_n = contact_ratio * self.mass * gravity
        if model.site_quat[model.site(IMU_SITE).id].tolist() != [1.0, 0.0, 0.0, 0.0]:
            raise ValueError("the IMU site must be aligned with the pelvis")
        self.pelvis_body = model.body("pelvis").id
        self.sole_ids = np.array([model.site(sole_sites[s]).id for s in _SIDES])
        self.ft_ids = np.array([model.site(FT_SITES[s]).id for s in _SIDES])
        self.foot_body = np.array([model.site_bodyid[i] for i in self.ft_ids])
        # The foot's mass below the sensor and its CoM (the foot body and any children).
        self.foot_mass = np.array([model.body_subtreemass[b] for b in self.foot_body])
        self.ankle_joint_ids = np.array(
            [[model.joint(ankle_joints[s][j]).id for j in range(2)] for s in _SIDES]
        )
        hinges = [i for i in range(model.njnt) if model.jnt_type[i] == mujoco.mjtJoint.mjJNT_HINGE]
        self.encoder_qadr = np.array([model.jnt_qposadr[j] for j in hinges])
        # Observer: error poles both at -b (b = 2π·bandwidth) on c̈ = a.
        b = 2.0 * math.pi * observer_bandwidth_hz
        self.l1 = 2.0 * b
        self.l2 = b * b
        self.estimate = Estimate()
        self.attitude = AttitudeFilter(dt, attitude_filter_s)
        self._state = new_group(STATE_DTYPE, was=True)
        state = field_views(self._state)
        self.anchor, self.point = state["anchor"], state["point"]
        self._was, self._obs = state["was"], state["obs"]
        self._sensors = new_group(SENSORS_DTYPE)
        sensors = field_views(self._sensors)
        self._ft_force, self._ft_torque = sensors["ft_force"], sensors["ft_torque"]
        self._imu_accel, self._offset_acc = sensors["imu_accel"], sensors["offset_acc"]
        d = self.data
        self._posture = (d.site_xpos, d.site_xmat, d.subtree_com, d.xaxis, d.xmat)
        self._model = new_group(
            MODEL_DTYPE,
            sole_sites=self.sole_ids,
            ft_sites=self.ft_ids,
            foot_bodies=self.foot_body,
            pelvis_body=self.pelvis_body,
            ankle_joints=self.ankle_joint_ids,
            foot_mass=self.foot_mass,
            gravity=self.gravity,
            contact_force_n=self.contact_force_n,
            dt=self.dt,
            omega=self.omega,
            l1=self.l1,
            l2=self.l2,
            half_length_m=float(sole_half_m[0]),
            half_width_m=float(sole_half_m[1]),
            pivot_force_n=PIVOT_SHARE * self.mass * gravity,
            external_force_s=float(external_force_s),
            mass_kg=self.mass,
        )

    def reset(self, foot_left: _FloatArray, foot_right: _FloatArray) -> None:
        """Start at rest with both feet down at the plan's first foot positions.

        The observer starts at the first record's kinematic CoM.
        """
        self.anchor[0] = foot_left
        self.anchor[1] = foot_right
        self.point[:] = 0.0
        self.attitude.started = False
        self.estimate.contact[:] = True
        self._was[:] = True
        self._obs[:] = 0.0  # CoM and velocity; not started

    def update(self, record: SensorRecord, com_offset_acc: _FloatArray | None = None) -> Estimate:
        """Estimate the state from one sensor record (see the module docstring).

        Args:
            record: the sensors of this tick.
            com_offset_acc: (2,) the horizontal acceleration of the CoM relative to the
                pelvis, world [m/s²] (the controller's plan of it); none when omitted.

        MuJoCo's forward kinematics of the controller's model gives the posture; the
        arithmetic of steps 2-5 is compiled (:func:`ezr.control.estimator_kernel.estimate`).
        """
        d, m, est = self.data, self.model, self.estimate
        d.qpos[0:3] = 0.0
        d.qpos[3:7] = self.attitude.update(record.imu_quat, record.imu_gyro)
        d.qpos[self.encoder_qadr] = record.encoders
        self._kinematics(m, d)
        self._com_pos(m, d)
        self._ft_force[...] = record.ft_force
        self._ft_torque[...] = record.ft_torque
        self._imu_accel[...] = record.imu_accel
        if com_offset_acc is None:
            self._offset_acc[...] = 0.0
        else:
            self._offset_acc[...] = com_offset_acc
        estimate(*self._posture, self._sensors, self._model, self._state, est.group)
        return est
