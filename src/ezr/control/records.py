"""What crosses the line between the simulated robot and its controller.

The controller (:mod:`ezr.control`) receives a :class:`SensorRecord` every control tick
and the plan as a :class:`Reference` once; it never sees the simulator's state
(``mujoco.MjData``) and no module of :mod:`ezr.control` imports :mod:`ezr.sim` (a test
checks both).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

__all__ = ["Reference", "SensorRecord"]

_FloatArray = NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class SensorRecord:
    """One reading of the robot's sensors (:mod:`ezr.robots.sensors`), as delivered.

    Attributes:
        t: the control tick's time [s]; the values may be older (sensor delay).
        encoders: (nj,) hinge angles in model order [rad].
        imu_quat: (4,) pelvis orientation, w x y z, world.
        imu_gyro: (3,) pelvis angular velocity, pelvis axes [rad/s].
        imu_accel: (3,) specific force at the IMU, pelvis axes [m/s²].
        ft_force: (2, 3) ankle F/T forces, left then right, sensor axes: the force the
            foot exerts on the leg [N].
        ft_torque: (2, 3) ankle F/T torques about the sensor sites, the same convention
            [N·m].
    """

    t: float
    encoders: _FloatArray
    imu_quat: _FloatArray
    imu_gyro: _FloatArray
    imu_accel: _FloatArray
    ft_force: _FloatArray
    ft_torque: _FloatArray


@dataclass(frozen=True)
class Reference:
    """The plan at every control tick, as the controller gets it.

    Attributes:
        t: (K,) control tick times [s].
        joint_names: the pattern's joints, the column order of ``q``.
        q: (K, nj) planned joint angles [rad].
        com: (K, 3) planned CoM, world [m].
        com_vel: (K, 3) its time derivative [m/s].
        zmp: (K, 2) planned ZMP, world [m].
        foot_left: (K, 3) planned left sole center, world [m].
        foot_right: (K, 3) planned right sole center [m].
        support: (K,) planned support: 0 double, 1 left, 2 right.
        gravity: g [m/s²].
        base_pos: (K, 3) planned pelvis position, world [m].
        base_quat: (K, 4) planned pelvis orientation, w x y z.
        servo_kp: (nj,) stiffness the joint servos are set to, ``q`` column order (0 for
            a joint without one) [N·m/rad]: a setting of the robot's, as on hardware,
            where the controller configures its servos.
        servo_kv: (nj,) the servos' damping [N·m·s/rad].
        yaw: (K, 3) planned headings of the pelvis, the left and the right sole, world,
            unwrapped [rad]; None on a straight walk (all 0).
        pitch: (K, 2) planned pitch of the left and the right sole, toe down positive
            [rad]; None on flat feet.
    """

    t: _FloatArray
    joint_names: tuple[str, ...]
    q: _FloatArray
    com: _FloatArray
    com_vel: _FloatArray
    zmp: _FloatArray
    foot_left: _FloatArray
    foot_right: _FloatArray
    support: NDArray[np.int64]
    gravity: float
    base_pos: _FloatArray
    base_quat: _FloatArray
    servo_kp: _FloatArray
    servo_kv: _FloatArray
    yaw: _FloatArray | None = None
    pitch: _FloatArray | None = None

    def rows(self, ticks: slice) -> Reference:
        """The reference at some ticks only (every per-tick array sliced)."""
        per_tick = {f.name: getattr(self, f.name)[ticks] for f in dataclasses.fields(self)
                    if isinstance(getattr(self, f.name), np.ndarray)
                    and getattr(self, f.name).shape[:1] == self.t.shape}  # fmt: skip
        return dataclasses.replace(self, **per_tick)
