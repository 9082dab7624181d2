"""State estimation from the robot's sensors: CoM, its velocity, the DCM, ZMP and contacts.

Everything comes from a :class:`~ezr.control.records.SensorRecord` and the controller's
own (nominal, planning) model of the robot:

1. **Posture.** The encoders and the IMU orientation set the controller's copy of the
   model with the pelvis at the origin; its forward kinematics gives, relative to the
   pelvis, the CoM, the soles and the F/T sensors.
2. **Contact.** A foot is in contact while the floor's normal force on it, from its
   ankle F/T sensor, exceeds ``contact_ratio`` of the robot's weight.
3. **Where the robot is (leg odometry).** Each foot in contact is assumed to stay where it
   touched down (its *anchor*); the pelvis is placed so that the loaded feet sit on their
   anchors (weighted by their normal forces). A foot's anchor is set when it touches down,
   from the pelvis position the other foot gives. The walk's first anchors are the plan's
   first foot positions (where the robot is put down).
4. **ZMP.** The floor's wrench on each foot is the F/T wrench negated, less the foot's own
   weight below the sensor; the ZMP is the point of the floor plane where the summed
   wrench of the feet in contact has no horizontal moment.
5. **CoM velocity.** A Luenberger observer of the linear inverted pendulum
   ``c̈ = ω² (c - p)`` driven by the measured ZMP ``p`` and corrected by the kinematic
   CoM, with both error poles at ``observer_bandwidth_hz``; the DCM is ``c + ċ/ω``.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ezr.control.records import SensorRecord

if TYPE_CHECKING:
    import mujoco

__all__ = ["Estimate", "Estimator"]

_FloatArray = NDArray[np.float64]
_SIDES = ("left", "right")


class Estimate:
    """The estimator's output at one tick (arrays updated in place, tick after tick).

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
        pelvis: (3,) pelvis position, world [m].
    """

    def __init__(self) -> None:
        self.com = np.zeros(3)
        self.com_kinematic = np.zeros(3)
        self.com_vel = np.zeros(2)
        self.dcm = np.zeros(2)
        self.zmp = np.zeros(2)
        self.contact = np.ones(2, dtype=bool)
        self.normal_force = np.zeros(2)
        self.foot_cop = np.zeros((2, 2))
        self.sole = np.zeros((2, 3))
        self.ankle_axes = np.zeros((2, 2, 2))
        self.pelvis = np.zeros(3)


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
        # Observer: error poles both at -b (b = 2π·bandwidth) on the pendulum's dynamics.
        b = 2.0 * math.pi * observer_bandwidth_hz
        self.l1 = 2.0 * b
        self.l2 = b * b + self.omega**2
        self.anchor = np.zeros((2, 3))
        self.estimate = Estimate()
        self._c = np.zeros(2)
        self._v = np.zeros(2)

    def reset(self, foot_left: _FloatArray, foot_right: _FloatArray) -> None:
        """Start at rest with both feet down at the plan's first foot positions.

        The observer starts at the first record's kinematic CoM.
        """
        self.anchor[0] = foot_left
        self.anchor[1] = foot_right
        self.estimate.contact[:] = True
        self._was = np.ones(2, dtype=bool)
        self._v[:] = 0.0
        self._started = False

    def update(self, record: SensorRecord) -> Estimate:
        """Estimate the state from one sensor record (see the module docstring)."""
        d, m, est = self.data, self.model, self.estimate
        d.qpos[0:3] = 0.0
        d.qpos[3:7] = record.imu_quat
        d.qpos[self.encoder_qadr] = record.encoders
        self._kinematics(m, d)
        self._com_pos(m, d)
        sole_rel = d.site_xpos[self.sole_ids]  # pelvis at the origin
        ft_pos = d.site_xpos[self.ft_ids]
        ft_rot = d.site_xmat[self.ft_ids].reshape(2, 3, 3)
        foot_com = d.subtree_com[self.foot_body]

        # The floor's wrench on each foot, world axes, about its sensor site.
        force = np.einsum("fij,fj->fi", ft_rot, record.ft_force)
        torque = np.einsum("fij,fj->fi", ft_rot, record.ft_torque)
        weight = np.zeros((2, 3))
        weight[:, 2] = -self.foot_mass * self.gravity
        f_floor = -force - weight
        tau_floor = -torque - np.cross(foot_com - ft_pos, weight)
        fz = f_floor[:, 2]
        was = self._was
        contact = fz > self.contact_force_n
        loaded = contact.copy()
        est.contact[:] = contact
        est.normal_force[:] = fz

        # Leg odometry: loaded feet stay on their anchors (with nothing loaded, the feet
        # last in contact, e.g. both before the first touch of the floor).
        if contact.any():
            w = np.where(contact, fz, 0.0)
        else:
            w = was.astype(float)
            contact = was
        pelvis = (w[:, None] * (self.anchor - sole_rel)).sum(axis=0) / w.sum()
        for i in range(2):
            if contact[i] and not was[i]:
                self.anchor[i] = pelvis + sole_rel[i]
                self.anchor[i, 2] = self.anchor[1 - i, 2] if contact[1 - i] else 0.0
        self._was = contact
        est.pelvis[:] = pelvis
        est.sole[:] = pelvis + sole_rel
        est.com_kinematic[:] = pelvis + d.subtree_com[self.pelvis_body]
        floor_z = float(np.mean(self.anchor[:, 2]))

        # ZMP of the feet in contact, on the floor plane.
        sites = pelvis + ft_pos
        cop = np.full((2, 2), np.nan)
        h = sites[:, 2] - floor_z
        for i in range(2):
            if loaded[i]:
                cop[i, 0] = sites[i, 0] - (tau_floor[i, 1] + h[i] * f_floor[i, 0]) / fz[i]
                cop[i, 1] = sites[i, 1] + (tau_floor[i, 0] - h[i] * f_floor[i, 1]) / fz[i]
        est.foot_cop[:] = cop
        if loaded.any():
            w = np.where(loaded, fz, 0.0)
            est.zmp[:] = np.nansum(w[:, None] * cop, axis=0) / w.sum()
        else:
            est.zmp[:] = np.nan

        # Ankle joint axes (world x, y components), for foot damping.
        axes = d.xaxis[self.ankle_joint_ids]  # (2, 2, 3): foot, (roll, pitch), xyz
        est.ankle_axes[:] = np.transpose(axes[:, :, :2], (0, 2, 1))

        # The pendulum observer.
        ck = est.com_kinematic[:2]
        if not self._started:
            self._c[:] = ck
            self._started = True
        dt, om2 = self.dt, self.omega**2
        p = est.zmp if loaded.any() else self._c
        acc = om2 * (self._c - p)
        self._c += self._v * dt + 0.5 * acc * dt * dt
        self._v += acc * dt
        r = ck - self._c
        self._c += self.l1 * dt * r
        self._v += self.l2 * dt * r
        est.com[:2] = self._c
        est.com[2] = est.com_kinematic[2]
        est.com_vel[:] = self._v
        est.dcm[:] = self._c + self._v / self.omega
        return est
