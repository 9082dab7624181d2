"""What the planner knows of the robot: :class:`RobotParams` (``[robot]``)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from numpy.typing import NDArray

from ezr.errors import ConfigError
from ezr.limits import _check_table

__all__ = ["RobotParams"]


@dataclass(frozen=True)
class RobotParams:
    """What the planner needs to know of the robot.

    Attributes:
        mass_kg: total mass m [kg].
        com_height_m: CoM height above the sole plane at the standing posture, held
            constant by the planner [m].
        inertia_kgm2: (3, 3) inertia tensor about the CoM at the standing posture, world
            axes [kg·m²] (tensor form: off-diagonal entries are -∫xy dm).
        foot_length_m: length of the rectangular sole along x [m]; the sole center is the
            rectangle's center.
        foot_width_m: width of the rectangular sole along y [m].
        hip_width_m: lateral distance between the two hip joints [m].
        leg_length_m: distance from the hip joint to the sole with the knee straight [m].
        com_above_hip_m: height of the CoM above the hip joints at the standing posture [m].
        name: the packaged robot (:mod:`ezr.robots`) whose MuJoCo model the joint motion,
            the multibody check and the simulation use; in a TOML file, ``[robot] name``
            also takes that robot's figures before the other ``[robot]`` keys override
            them.
    """

    # The defaults are MARI-3's figures at its ``stand`` keyframe, as MuJoCo computes them
    # (``robots/models/mari3/figures.json``; a test checks that the two agree).
    mass_kg: float = 40.0
    com_height_m: float = 0.5554631519255278
    inertia_kgm2: tuple[tuple[float, float, float], ...] = (
        (3.8299809658840567, 3.903127820947816e-18, 0.27503571146713046),
        (3.903127820947816e-18, 3.645055902685227, -1.3877787807814457e-17),
        (0.27503571146713046, -1.3877787807814457e-17, 0.4699549368011706),
    )
    foot_length_m: float = 0.22
    foot_width_m: float = 0.12
    hip_width_m: float = 0.16
    leg_length_m: float = 0.5900000000000001
    com_above_hip_m: float = 0.03046315192552873
    name: str = "mari3"

    #: Valid ranges of the robot's scalar figures (SI units): wide enough for any
    #: humanoid, narrow enough that the arithmetic cannot overflow or divide by (almost)
    #: zero.
    _RANGES: ClassVar[dict[str, tuple[float, float]]] = {
        "mass_kg": (0.1, 1000.0),
        "com_height_m": (0.05, 5.0),
        "foot_length_m": (0.01, 1.0),
        "foot_width_m": (0.01, 1.0),
        "hip_width_m": (0.01, 2.0),
        "leg_length_m": (0.05, 5.0),
        "com_above_hip_m": (-1.0, 1.0),
    }

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise ConfigError(f"robot name={self.name!r} must be a robot's name (ezr robots)")
        _check_table(self, self._RANGES)
        inertia = np.asarray(self.inertia_kgm2, dtype=float)
        if inertia.shape != (3, 3):
            raise ConfigError(f"inertia_kgm2 has shape {inertia.shape}: expected (3, 3)")
        if not np.all(np.isfinite(inertia)) or np.abs(inertia).max() > 1e4:
            raise ConfigError(
                f"inertia_kgm2={inertia.tolist()} must be finite, entries within ±1e4 kg·m²"
            )
        if not np.allclose(inertia, inertia.T, atol=1e-12):
            raise ConfigError(f"inertia_kgm2={inertia.tolist()} must be symmetric")
        if np.linalg.eigvalsh(inertia).min() <= 0.0:
            raise ConfigError(f"inertia_kgm2={inertia.tolist()} must be positive definite")
        object.__setattr__(self, "inertia_kgm2", tuple(tuple(map(float, r)) for r in inertia))
        hip_height = self.com_height_m - self.com_above_hip_m
        if hip_height >= self.leg_length_m:
            raise ConfigError(
                f"com_height_m={self.com_height_m} is above leg reach: the hips would be at "
                f"{hip_height:.3f} m but leg_length_m={self.leg_length_m} (valid: "
                f"com_height_m < {self.leg_length_m + self.com_above_hip_m:.3f})"
            )

    @property
    def inertia(self) -> NDArray[np.float64]:
        """(3, 3) inertia tensor about the CoM at the standing posture [kg·m²]."""
        return np.array(self.inertia_kgm2, dtype=float)
