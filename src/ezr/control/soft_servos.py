"""Corrections for soft joint servos: the pelvis held upright, the weight shared by torque.

With stiff position servos the joints are where the targets put them, and so are the
pelvis and the load split between the feet. At a real robot's PD gains (the G1's: 100
N·m/rad at the hips, 40 at the ankles) neither holds:

1. **Pelvis inclination** (:class:`PelvisInclination`). A small error in the hips' load
   tilts the pelvis (on the G1 2-3° within four steps), and the swing foot, placed from
   an upright pelvis, lands off (19 mm short and 17 mm out). The pelvis's roll and pitch
   as the IMU measures them, in its heading's frame, are integrated into the support
   legs' hip roll and pitch targets, ``δ̇ = k θ`` (``pelvis_gain_per_s``), at most
   ``max_pelvis_offset_rad``. The swing leg turns with the pelvis: a forward pitch of 4°
   after a 40 N push put the G1's swing foot 5 cm short of its landing spot. Its hip
   pitch target is turned back by the pitch itself, ``-s θ_y`` (``swing_pitch_share``),
   so that its thigh keeps the pitch the plan gave it in the world. Not its roll: the
   G1's hip roll axis comes after its hip pitch, turned with the flexed thigh, and
   turning it back yawed the landings (the S-curve's steps 3.4° off their yaw).
2. **Load split** (:class:`LoadSplit`). In double support a stiff robot's legs move the
   ZMP between the feet through their lengths (foot force difference control); soft legs
   are springs and the weight goes over as their torques say. The planned feed-forward
   torques share the weight as the plan's ZMP does; the corrected ZMP asks for another
   share ``s_d`` (where it lies between the feet). The vertical force ``Δf`` moved from
   the right foot to the left, ``Δf = g_t (s_d - s_plan) F + g_f (s_d F - f_left)``
   (``load_split_gain``, ``load_feedback_gain``; ``F`` the measured total), becomes
   joint torques ``Δτ = -(J_L,z - J_R,z)ᵀ Δf`` (the soles' vertical Jacobian rows at the
   planned posture) and servo offsets ``Δτ / kp``.

Both are off (gain 0) unless a robot's entry turns them on.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ezr.control.records import Reference
from ezr.errors import ConfigError
from ezr.planning.frames import quat_roll_pitch

if TYPE_CHECKING:
    import mujoco

    from ezr.control.feedforward import InverseDynamics
    from ezr.params.loop import StabilizerParams
    from ezr.robots.registry import Robot

__all__ = ["LoadSplit", "PelvisInclination", "load_split_on", "soft_servo_corrections"]

_FloatArray = NDArray[np.float64]


def _axis_sign(model: mujoco.MjModel, joint: str, axis: int) -> float:
    """+1 or -1: the joint turns about + or - its body's ``axis`` (0: x, 1: y).

    Raises:
        ConfigError: the joint's axis is not along that axis of its body.
    """
    direction = model.jnt_axis[model.joint(joint).id]
    if abs(direction[axis]) < 0.9:
        raise ConfigError(
            f"pelvis inclination control needs joint {joint!r} about its body's "
            f"{'xy'[axis]} axis; its axis is {np.round(direction, 3).tolist()}"
        )
    return float(np.sign(direction[axis]))


class PelvisInclination:
    """The pelvis held upright, the swing hip turned back with it (module docstring, 1).

    Args:
        model: the controller's model of the robot.
        ref: the plan at the control ticks.
        leg_joints: each leg's joints by side, from the hip down: yaw, roll, pitch, ….
        gain_per_s: ``k`` [1/s].
        max_offset_rad: the largest hip offset [rad].
        swing_share: ``s``, the share of the pitch the swing leg's hip is turned back by.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        ref: Reference,
        leg_joints: dict[str, tuple[str, ...]],
        gain_per_s: float,
        max_offset_rad: float,
        swing_share: float = 0.0,
    ) -> None:
        names = list(ref.joint_names)
        self.columns = np.array(
            [[names.index(leg_joints[s][1]), names.index(leg_joints[s][2])]
             for s in ("left", "right")], dtype=np.int64)  # fmt: skip
        self.signs = np.array(
            [[_axis_sign(model, leg_joints[s][1], 0), _axis_sign(model, leg_joints[s][2], 1)]
             for s in ("left", "right")])  # fmt: skip
        self.rate = gain_per_s * float(ref.t[1] - ref.t[0])
        self.limit = max_offset_rad
        self.swing_share = swing_share
        self.offset = np.zeros(2)  # roll, pitch [rad]

    def __call__(self, support: int, imu_quat: _FloatArray, ctrl: _FloatArray) -> None:
        """Integrate the pelvis's tilt into the support legs' hips; turn the swing leg's back.

        The support legs' hips get the integrated offsets; the swing leg's hip pitch is
        turned back by ``swing_share`` of the pitch itself.
        """
        roll, pitch = quat_roll_pitch(*map(float, imu_quat))
        limit = self.limit
        self.offset[0] = min(max(self.offset[0] + self.rate * roll, -limit), limit)
        self.offset[1] = min(max(self.offset[1] + self.rate * pitch, -limit), limit)
        for i, code in ((0, 1), (1, 2)):
            if support == 0 or support == code:
                ctrl[self.columns[i]] += self.signs[i] * self.offset
            elif self.swing_share > 0.0:
                ctrl[self.columns[i, 1]] -= self.swing_share * self.signs[i, 1] * pitch


def _share(p: _FloatArray, left: _FloatArray, right: _FloatArray) -> float:
    """Where ``p`` lies from the right foot (0) to the left (1), clipped."""
    axis = left - right
    share = float(np.dot(p - right, axis) / max(float(np.dot(axis, axis)), 1e-12))
    return min(max(share, 0.0), 1.0)


class LoadSplit:
    """The double support's load split by joint torques (module docstring, 2).

    Args:
        ref: the plan at the control ticks, with the servo gains.
        dynamics: the plan's inverse dynamics (:func:`ezr.control.feedforward.inverse_dynamics`):
            its soles' vertical Jacobian rows and the load share its wrenches carry.
        gain: ``g_t``, the share of the planned-to-corrected split realized.
        feedback_gain: ``g_f``, on the left foot's measured load error.
    """

    def __init__(
        self, ref: Reference, dynamics: InverseDynamics, gain: float, feedback_gain: float
    ) -> None:
        self.gain = gain
        self.feedback_gain = feedback_gain
        kp = np.asarray(ref.servo_kp, dtype=float)
        self.inv_kp = np.where(kp > 0.0, 1.0 / np.where(kp > 0.0, kp, 1.0), 0.0)
        self.rows = np.zeros((ref.t.shape[0], len(ref.joint_names)))
        self.planned = np.zeros(ref.t.shape[0])
        self.refresh(0, ref.t.shape[0], ref, dynamics)

    def refresh(self, k0: int, stop: int, part: Reference, dynamics: InverseDynamics) -> None:
        """Ticks ``k0`` to ``stop`` from a plan ``part`` (and its dynamics) that starts at ``k0``.

        The rows ``(J_L,z - J_R,z)`` at the planned double supports' postures (0 in single
        support); the share is the left foot's of the load the feed-forward torques carry.
        """
        n = stop - k0
        double = (np.asarray(part.support[:n]) == 0)[:, None]
        self.rows[k0:stop] = np.where(double, dynamics.sole_z[:n, 0] - dynamics.sole_z[:n, 1], 0.0)
        self.planned[k0:stop] = dynamics.left_share[:n]

    def __call__(
        self,
        k: int,
        ref: Reference,
        desired: _FloatArray,
        soles: _FloatArray,
        normal_force: _FloatArray,
        ctrl: _FloatArray,
    ) -> None:
        """Add tick ``k``'s offsets (a planned double support only) to ``ctrl``.

        ``desired``: the corrected ZMP; ``soles``: (2, 3) the estimated sole centers;
        ``normal_force``: (2,) measured. The planned share is the one the feed-forward
        torques carry (:func:`ezr.control.feedforward.left_share`).
        """
        if ref.support[k] != 0:
            return
        total = float(normal_force[0] + normal_force[1])
        wanted = _share(desired, soles[0, :2], soles[1, :2])
        moved = self.gain * (wanted - self.planned[k]) * total
        moved += self.feedback_gain * (wanted * total - float(normal_force[0]))
        ctrl -= moved * self.rows[k] * self.inv_kp


def soft_servo_corrections(
    ref: Reference,
    robot: Robot,
    params: StabilizerParams,
    model: mujoco.MjModel,
    dynamics: InverseDynamics | None,
) -> tuple[PelvisInclination | None, LoadSplit | None]:
    """The corrections ``params`` turns on for ``robot`` (None for one that is off).

    ``dynamics``: the plan's inverse dynamics, needed where the load split is on.
    """
    pelvis = None
    if params.pelvis_gain_per_s > 0.0 or params.swing_pitch_share > 0.0:
        pelvis = PelvisInclination(model, ref, robot.leg_joints, params.pelvis_gain_per_s,
                                   params.max_pelvis_offset_rad,
                                   params.swing_pitch_share)  # fmt: skip
    split = None
    if load_split_on(params):
        assert dynamics is not None
        split = LoadSplit(ref, dynamics, params.load_split_gain, params.load_feedback_gain)
    return pelvis, split


def load_split_on(params: StabilizerParams) -> bool:
    """Whether ``params`` turns the double support's load split by torque on."""
    return params.load_split_gain > 0.0 or params.load_feedback_gain > 0.0
