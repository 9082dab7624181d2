"""The sensors a real biped has, added to every packaged model as MuJoCo sensors.

What a controller may read (:mod:`ezr.control`) is exactly these, never the simulator's
state:

* joint encoders: a ``jointpos`` sensor ``encoder_<joint>`` on every hinge [rad];
* an IMU on the pelvis (site ``imu`` at the pelvis frame): ``imu_quat`` (orientation,
  w x y z, world), ``imu_gyro`` (angular velocity, site axes) [rad/s] and ``imu_accel``
  (specific force, site axes) [m/s²];
* a 6-axis force/torque sensor at each ankle (site ``<side>_ft`` at the foot body's
  frame, between the leg and the foot): ``<side>_ft_force`` [N] and ``<side>_ft_torque``
  [N·m], site axes. MuJoCo reports the wrench the foot exerts on the leg above it; the
  estimator turns it into the floor's wrench on the foot (see
  :meth:`ezr.control.estimator.Estimator.update`).

A hand-written model gets them from :func:`add_sensors` when it is loaded
(:func:`ezr.robots.model.load_model`); a URDF-built one when it is assembled
(:mod:`ezr.robots.urdf`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import mujoco

__all__ = ["FT_SITES", "IMU_SITE", "add_sensors", "encoder_name", "foot_bodies"]

#: The IMU's site, on the pelvis body at its frame.
IMU_SITE = "imu"
#: The ankle force/torque sensors' sites, on the foot bodies at their frames.
FT_SITES = {"left": "left_ft", "right": "right_ft"}


def encoder_name(joint: str) -> str:
    """The name of a hinge's encoder sensor."""
    return f"encoder_{joint}"


def foot_bodies(spec: mujoco.MjSpec) -> dict[str, str]:
    """The bodies that carry the sole collision boxes (``<side>_foot_collision``)."""
    return {side: str(spec.geom(f"{side}_foot_collision").parent.name)
            for side in ("left", "right")}  # fmt: skip


def add_sensors(spec: mujoco.MjSpec, feet: dict[str, str]) -> None:
    """Add the encoders, the pelvis IMU and the ankle F/T sensors to a robot's spec.

    Args:
        spec: the robot (a body ``pelvis`` with the free joint, hinges, the foot bodies).
        feet: per side, the foot body (:func:`foot_bodies`).
    """
    import mujoco

    obj = mujoco.mjtObj
    spec.body("pelvis").add_site(name=IMU_SITE, size=[0.01, 0.01, 0.01])
    spec.add_sensor(name="imu_quat", type=mujoco.mjtSensor.mjSENS_FRAMEQUAT,
                    objtype=obj.mjOBJ_SITE, objname=IMU_SITE)  # fmt: skip
    spec.add_sensor(name="imu_gyro", type=mujoco.mjtSensor.mjSENS_GYRO,
                    objtype=obj.mjOBJ_SITE, objname=IMU_SITE)  # fmt: skip
    spec.add_sensor(name="imu_accel", type=mujoco.mjtSensor.mjSENS_ACCELEROMETER,
                    objtype=obj.mjOBJ_SITE, objname=IMU_SITE)  # fmt: skip
    for side in ("left", "right"):
        site = FT_SITES[side]
        spec.body(feet[side]).add_site(name=site, size=[0.01, 0.01, 0.01])
        spec.add_sensor(name=f"{site}_force", type=mujoco.mjtSensor.mjSENS_FORCE,
                        objtype=obj.mjOBJ_SITE, objname=site)  # fmt: skip
        spec.add_sensor(name=f"{site}_torque", type=mujoco.mjtSensor.mjSENS_TORQUE,
                        objtype=obj.mjOBJ_SITE, objname=site)  # fmt: skip
    for joint in spec.joints:
        if joint.type == mujoco.mjtJoint.mjJNT_HINGE:
            spec.add_sensor(name=encoder_name(joint.name), type=mujoco.mjtSensor.mjSENS_JOINTPOS,
                            objtype=obj.mjOBJ_JOINT, objname=joint.name)  # fmt: skip
