"""What porting a biped from its URDF takes beyond the URDF: :class:`UrdfPort` and :class:`Sole`.

:func:`ezr.robots.port.build_port` builds the model from them; a registry entry
(:class:`ezr.robots.registry.Robot`) names its port.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

__all__ = ["Sole", "UrdfPort"]


@dataclass(frozen=True)
class Sole:
    """One sole's rectangle in its foot body: where it is and how large.

    Attributes:
        center: the sole's center, on its underside, in the foot body [m].
        half: half its length (along the foot's x) and half its width [m].
    """

    center: tuple[float, float, float]
    half: tuple[float, float]


@dataclass(frozen=True)
class UrdfPort:
    """A biped described by its URDF and the few facts a URDF does not state.

    Everything else is read from the URDF (:func:`ezr.robots.port.build_port`): the
    joints and their order, ranges, effort and speed limits, masses and inertias, the
    base (its root link), the soles (measured from the feet's collision geometry) and a
    standing height chosen from the joint ranges and the default gait's reach.

    Attributes:
        urdf: the URDF file: a path, or ``example-robot-data:<path>`` for a file of the
            ``example-robot-data`` package.
        legs: per side (``"left"``, ``"right"``), the six leg joints from the hip down:
            hip yaw, roll, pitch, knee, ankle pitch, roll.
        torso: the link whose frame is the torso (where its IMU would be).
        packages: ``package://NAME/`` folders the URDF's mesh paths use, by name
            (``example-robot-data`` is known).
        soles: per side, the sole rectangle, over the one measured from the foot.
        efforts: per joint, the torque limit [N·m] over the URDF's; the one figure that
            limits both the joint and its servo.
        hip_ratio: the standing hips' height as a share of the straight leg's, over the
            one chosen (:func:`ezr.robots.port.choose_hip_ratio`).
        armature: every hinge's reflected rotor inertia [kg·m²] (a URDF has none).
        kp_per_nm: servo stiffness per N·m of effort limit [1/rad].
        kv_per_kp: servo damping as a share of its stiffness [s].
    """

    urdf: str
    legs: Mapping[str, tuple[str, ...]]
    torso: str
    packages: Mapping[str, str] = field(default_factory=dict)
    soles: Mapping[str, Sole] | None = None
    efforts: Mapping[str, float] = field(default_factory=dict)
    hip_ratio: float | None = None
    armature: float = 0.03
    kp_per_nm: float = 300.0
    kv_per_kp: float = 0.02
