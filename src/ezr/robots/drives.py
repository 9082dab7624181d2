"""The drives of the URDF robots: each hinge's servo gains, rotor inertia and friction.

The G1's are the vendor's published figures (:data:`G1_DRIVES`, cited in its model's
README); Talos's are servos at a stiffness per newton-metre of effort limit
(:func:`per_nm_drive`). :mod:`ezr.robots.urdf` gives them to the assembled models.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from ezr.errors import ConfigError

__all__ = [
    "G1_CONTACT_POINTS",
    "G1_DRIVES",
    "MEASURED_DRIVES",
    "Drive",
    "g1_drive",
    "per_nm_drive",
]

#: The name of the model numeric that marks its servos, armature and joint friction as
#: the real robot's published figures (the G1's): the hardware profile keeps them.
MEASURED_DRIVES = "ezr_measured_drives"

#: The G1's contact spheres (its URDF's ``ankle_roll_link`` collisions, as Menagerie's
#: ``g1.xml`` places its foot spheres): center in the ankle-roll link and radius [m].
G1_CONTACT_POINTS = (
    (-0.05, 0.025, -0.03, 0.005),
    (-0.05, -0.025, -0.03, 0.005),
    (0.12, 0.03, -0.03, 0.005),
    (0.12, -0.03, -0.03, 0.005),
)
#: Talos's servo stiffness per newton-metre of effort limit [1/rad] (its damping kv and
#: the reflected rotor inertia given to every hinge are in its builder).
_KP_PER_NM = 300.0


@dataclass(frozen=True)
class Drive:
    """One hinge's position servo and joint figures.

    Attributes:
        kp: servo stiffness [N·m/rad].
        kv: servo damping [N·m·s/rad].
        armature: reflected rotor inertia [kg·m²].
        damping: joint viscous damping beyond the servo's [N·m·s/rad].
        frictionloss: joint dry friction [N·m].
    """

    kp: float
    kv: float
    armature: float
    damping: float = 0.0
    frictionloss: float = 0.0


#: The G1's drives by joint class (the joint's name without side and ``_joint``): PD
#: gains (kp, kv) of Unitree's ``unitree_rl_gym`` ``deploy/deploy_real/configs/g1.yaml``
#: (legs ``kps``/``kds``, waist and arms ``arm_waist_kps``/``arm_waist_kds``) and the
#: armature of MuJoCo Menagerie's ``unitree_g1/g1_mjx.xml`` (the motors' rotor inertia
#: times the gear ratio squared), joint dry friction 0.1 N·m as there; the model's
#: README gives the sources.
G1_DRIVES: dict[str, Drive] = {
    "hip_pitch": Drive(100.0, 2.0, 0.01017752004, frictionloss=0.1),
    "hip_roll": Drive(100.0, 2.0, 0.025101925, frictionloss=0.1),
    "hip_yaw": Drive(100.0, 2.0, 0.01017752004, frictionloss=0.1),
    "knee": Drive(150.0, 4.0, 0.025101925, frictionloss=0.1),
    "ankle_pitch": Drive(40.0, 2.0, 0.00721945, frictionloss=0.1),
    "ankle_roll": Drive(40.0, 2.0, 0.00721945, frictionloss=0.1),
    "waist_yaw": Drive(300.0, 3.0, 0.01017752004, frictionloss=0.1),
    "waist_roll": Drive(300.0, 3.0, 0.00721945, frictionloss=0.1),
    "waist_pitch": Drive(300.0, 3.0, 0.00721945, frictionloss=0.1),
    "shoulder_pitch": Drive(100.0, 2.0, 0.003609725, frictionloss=0.1),
    "shoulder_roll": Drive(100.0, 2.0, 0.003609725, frictionloss=0.1),
    "shoulder_yaw": Drive(50.0, 2.0, 0.003609725, frictionloss=0.1),
    "elbow": Drive(50.0, 2.0, 0.003609725, frictionloss=0.1),
    "wrist_roll": Drive(20.0, 1.0, 0.003609725, frictionloss=0.1),
    "wrist_pitch": Drive(20.0, 1.0, 0.00425, frictionloss=0.1),
    "wrist_yaw": Drive(20.0, 1.0, 0.00425, frictionloss=0.1),
}


def g1_drive(joint: str, effort: float) -> Drive:
    """The G1 hinge ``joint``'s drive (:data:`G1_DRIVES`); ``effort`` is not used."""
    name = joint.removesuffix("_joint").removeprefix("left_").removeprefix("right_")
    try:
        return G1_DRIVES[name]
    except KeyError:
        raise ConfigError(f"the G1 joint {joint!r} has no drive figures (G1_DRIVES)") from None


def per_nm_drive(
    armature: float, kv_per_kp: float, kp_per_nm: float = _KP_PER_NM
) -> Callable[[str, float], Drive]:
    """Servos at ``kp_per_nm`` per N·m of effort limit, ``kv = kv_per_kp · kp``."""

    def drive(joint: str, effort: float) -> Drive:
        kp = kp_per_nm * effort
        return Drive(kp=kp, kv=kv_per_kp * kp, armature=armature)

    return drive
