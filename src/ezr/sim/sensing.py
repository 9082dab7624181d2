"""The simulated robot's sensor readings as its controller receives them.

MuJoCo computes the sensors (:mod:`ezr.robots.sensors`) inside every physics step from
the state at the step's start, so a controller acting at tick ``k`` reads the state one
physics step (1 ms) old; a profile's ``delay_ticks`` adds whole ticks to that, and its
noise is drawn from the run's seeded generator.
"""

from __future__ import annotations

from collections import deque
from typing import TYPE_CHECKING

import numpy as np

from ezr.control.records import SensorRecord
from ezr.errors import SimulationError
from ezr.robots.sensors import FT_SITES, encoder_name
from ezr.sim.profile import Profile

if TYPE_CHECKING:
    import mujoco

__all__ = ["SensorReader"]


class SensorReader:
    """Reads ``MjData.sensordata`` into :class:`SensorRecord` s, with delay and noise.

    Args:
        model: the simulated model (with the sensors).
        profile: delay and noise.
        rng: the run's random generator.
    """

    def __init__(self, model: mujoco.MjModel, profile: Profile, rng: np.random.Generator) -> None:
        import mujoco

        def adr(name: str, dim: int) -> np.ndarray:
            try:
                s = model.sensor(name)
            except KeyError:
                raise SimulationError(
                    f"the model has no sensor {name!r}: load it with "
                    "ezr.robots.model.load_model(), which adds the robot's sensors"
                ) from None
            start = int(model.sensor_adr[s.id])
            return np.arange(start, start + dim)

        hinges = [model.joint(j).name for j in range(model.njnt)
                  if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE]  # fmt: skip
        self.enc = np.concatenate([adr(encoder_name(h), 1) for h in hinges])
        self.quat = adr("imu_quat", 4)
        self.gyro = adr("imu_gyro", 3)
        self.accel = adr("imu_accel", 3)
        self.force = np.stack([adr(f"{FT_SITES[s]}_force", 3) for s in ("left", "right")])
        self.torque = np.stack([adr(f"{FT_SITES[s]}_torque", 3) for s in ("left", "right")])
        self.index = np.concatenate(
            [self.enc, self.quat, self.gyro, self.accel, self.force.ravel(), self.torque.ravel()]
        )
        n_enc = self.enc.size
        p = profile
        self.std = np.concatenate([
            np.full(n_enc, p.encoder_noise_rad), np.full(4, p.quat_noise),
            np.full(3, p.gyro_noise_rps), np.full(3, p.accel_noise_mps2),
            np.full(6, p.force_noise_n), np.full(6, p.torque_noise_nm),
        ])  # fmt: skip
        self.noisy = p.noisy
        self.rng = rng
        self.split = np.cumsum([n_enc, 4, 3, 3, 6])
        self.buffer: deque[np.ndarray] = deque(maxlen=p.delay_ticks + 1)

    def read(self, data: mujoco.MjData, t: float) -> SensorRecord:
        """The record the controller gets at time ``t`` (call once per control tick)."""
        raw = data.sensordata[self.index]
        if self.noisy:
            raw = raw + self.std * self.rng.standard_normal(raw.size)
        self.buffer.append(raw)
        value = self.buffer[0]  # the oldest kept: delay_ticks ticks ago (or the first)
        enc, quat, gyro, accel, force, torque = np.split(value, self.split)
        quat = quat / np.linalg.norm(quat)
        return SensorRecord(
            t=t,
            encoders=enc,
            imu_quat=quat,
            imu_gyro=gyro,
            imu_accel=accel,
            ft_force=force.reshape(2, 3),
            ft_torque=torque.reshape(2, 3),
        )
