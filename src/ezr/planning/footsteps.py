"""Footsteps of a straight walk and the gait designer's boundary targets.

The walk starts with both feet side by side at x = 0, y = ±step_width/2. Step k
(k = 0 … steps−1) is a single support on foot ``k`` at x = k·stride; the swing foot goes
from its previous footstep to (k+1)·stride, except in the last step, where it lands
beside the support foot so that the robot ends standing with its feet side by side.

The designer chooses the CoM position in the support-foot frame at the start and end of
every single support from the closed-form 3-D linear inverted pendulum (LIPM) gait with
time constant Tc = sqrt(z/g), the ZMP fixed at the reference (X, Y):

* sagittal: the CoM passes symmetrically over the ZMP, from X − a to X + a, with the
  double support covering the rest of the stride at the boundary speed v:
  ``a = stride / (2 + T_ds·coth(T_ss/2Tc)/Tc)`` and ``v = a·coth(T_ss/2Tc)/Tc``;
* lateral: the CoM stays a distance c inside the ZMP at both ends, turning back at
  mid-phase, with ``c = (step_width − 2Y) / (2 + T_ds·tanh(T_ss/2Tc)/Tc)``;
* the first step starts, and the last step ends, with the LIPM CoM at rest: from rest
  at ``X + b/cosh(T_ss/Tc)`` the first step reaches ``X + b`` with speed
  ``b·tanh(T_ss/Tc)/Tc`` (the last step mirrors it), and ``b`` is chosen so that the
  neighbouring double support covers its distance at the mean of its two end speeds
  (likewise ``u`` laterally); the walk can so start from and stop at standing, and the
  double supports next to the first and last steps keep their ZMP inside the feet.

The single-support solver then finds the initial velocities that take the Eulerian
dynamics between these positions (shooting), starting from the LIPM velocities.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ezr.errors import ConfigError
from ezr.params import Config

__all__ = ["StepDesign", "design_steps", "hip_to_sole"]


@dataclass(frozen=True)
class StepDesign:
    """One single-support phase as the gait designer lays it out.

    Attributes:
        index: step number, from 0.
        support: ``"left"`` or ``"right"``.
        sole_world: (3,) sole center of the support foot, world frame [m].
        swing_from_world: (3,) swing foot's sole center at lift-off, world frame [m].
        swing_to_world: (3,) swing foot's sole center at touch-down, world frame [m].
        zmp_support: (2,) ZMP reference in the support-foot frame [m].
        com_start_support: (2,) CoM (x, y) at the start, support-foot frame [m].
        com_end_support: (2,) CoM (x, y) at the end, support-foot frame [m].
        lipm_velocity_start: (2,) LIPM CoM velocity at the start (the shooting guess),
            support-foot frame [m/s].
        yaw: heading of the support sole, world frame [rad]; the support-foot frame is
            turned by it (0 on a straight walk).
        swing_from_yaw: heading of the swing sole at lift-off [rad].
        swing_to_yaw: heading of the swing sole at touch-down [rad].
        single_support_s: the phase's duration [s]; None: the gait's.
    """

    index: int
    support: str
    sole_world: NDArray[np.float64]
    swing_from_world: NDArray[np.float64]
    swing_to_world: NDArray[np.float64]
    zmp_support: NDArray[np.float64]
    com_start_support: NDArray[np.float64]
    com_end_support: NDArray[np.float64]
    lipm_velocity_start: NDArray[np.float64]
    yaw: float = 0.0
    swing_from_yaw: float = 0.0
    swing_to_yaw: float = 0.0
    single_support_s: float | None = None


#: A point or vector, (x, y) or (x, y, z) [m].
_Point = Sequence[float] | NDArray[np.float64]


def _side(support: str) -> float:
    return 1.0 if support == "left" else -1.0


def design_steps(config: Config) -> list[StepDesign]:
    """Lay out the footsteps and the single-support boundary targets of a walk.

    Raises:
        ConfigError: the stride or step width is out of the leg's reach.
    """
    g, robot = config.gait, config.robot
    z = robot.com_height_m
    tc = math.sqrt(z / config.planner.gravity_mps2)
    t_ss, t_ds = g.single_support_s, g.double_support_s
    half = t_ss / (2.0 * tc)
    a = g.stride_m / (2.0 + t_ds / (tc * math.tanh(half)))
    c = (g.step_width_m - 2.0 * g.zmp_y_m) / (2.0 + t_ds * math.tanh(half) / tc)
    # Boundary speeds of the steady steps: sagittal v at ±a, lateral v_y at c.
    v = a / (tc * math.tanh(half))
    v_y = c * math.tanh(half) / tc
    # A first step that starts from LIPM rest at X + a0 ends at X + b = X + a0·cosh(T/Tc)
    # with speed k·b, k = tanh(T/Tc)/Tc (the last step mirrors it). b is chosen so that the
    # neighbouring double support covers its distance at the mean of its end speeds.
    k = math.tanh(t_ss / tc) / tc
    rest = 1.0 / math.cosh(t_ss / tc)
    if g.steps == 2:
        b = g.stride_m / (2.0 + t_ds * k)
        u = (g.step_width_m - 2.0 * g.zmp_y_m) / (2.0 + t_ds * k)
    else:
        b = (g.stride_m - a - t_ds * v / 2) / (1.0 + t_ds * k / 2)
        u = (g.step_width_m - 2.0 * g.zmp_y_m - c - t_ds * v_y / 2) / (1.0 + t_ds * k / 2)

    def lipm_v0(x_start: float, x_end: float, zmp: float) -> float:
        # Velocity that takes the LIPM from x_start to x_end in t_ss.
        s0 = x_start - zmp
        return ((x_end - zmp) - s0 * math.cosh(2 * half)) / (tc * math.sinh(2 * half))

    designs = []
    first = g.first_support
    other = "left" if first == "right" else "right"
    feet_x = {"left": 0.0, "right": 0.0}
    for step in range(g.steps):
        support = first if step % 2 == 0 else other
        swing = other if support == first else first
        side = _side(support)
        sole = np.array([step * g.stride_m, side * g.step_width_m / 2, 0.0])
        land_x = (step + 1) * g.stride_m if step < g.steps - 1 else step * g.stride_m
        swing_from = np.array([feet_x[swing], -side * g.step_width_m / 2, 0.0])
        swing_to = np.array([land_x, -side * g.step_width_m / 2, 0.0])
        feet_x[support] = sole[0]
        feet_x[swing] = land_x

        zmp = np.array([g.zmp_x_m, -side * g.zmp_y_m])
        inward = -side
        x_start, x_end = g.zmp_x_m - a, g.zmp_x_m + a
        y_start = y_end = zmp[1] + inward * c
        if step == 0:
            x_start, x_end = g.zmp_x_m + b * rest, g.zmp_x_m + b
            y_start, y_end = zmp[1] + inward * u * rest, zmp[1] + inward * u
        if step == g.steps - 1:
            x_start, x_end = g.zmp_x_m - b, g.zmp_x_m - b * rest
            y_start, y_end = zmp[1] + inward * u, zmp[1] + inward * u * rest
        v0 = np.array([lipm_v0(x_start, x_end, zmp[0]), lipm_v0(y_start, y_end, zmp[1])])
        designs.append(
            StepDesign(
                index=step,
                support=support,
                sole_world=sole,
                swing_from_world=swing_from,
                swing_to_world=swing_to,
                zmp_support=zmp,
                com_start_support=np.array([x_start, y_start]),
                com_end_support=np.array([x_end, y_end]),
                lipm_velocity_start=v0,
            )
        )
    _check_reach(config, designs)
    return designs


def _check_reach(config: Config, designs: list[StepDesign]) -> None:
    """Check that both legs reach their feet at every single-support boundary.

    The hips are taken at the CoM's horizontal position, ``com_above_hip_m`` below it and
    ``hip_width_m/2`` to each side; a leg may stretch to 98 % of ``leg_length_m`` (a
    straight knee is a singular configuration for the inverse kinematics).
    """
    robot, g = config.robot, config.gait
    limit = 0.98 * robot.leg_length_m
    across = np.array([0.0, robot.hip_width_m / 2])
    for d in designs:
        boundaries = (
            (d.sole_world[:2] + d.com_start_support, d.swing_from_world, across),
            (d.sole_world[:2] + d.com_end_support, d.swing_to_world, across),
        )
        reach = max(hip_to_sole(config, d, boundaries))
        if reach > limit:
            raise ConfigError(
                f"stride_m={g.stride_m} is out of reach: step {d.index} needs "
                f"{reach:.3f} m from hip to sole but the leg reaches at most "
                f"{limit:.3f} m (98 % of leg_length_m={robot.leg_length_m:.3f}); the "
                f"reach is set by stride_m, step_width_m={g.step_width_m}, zmp_x_m="
                f"{g.zmp_x_m}, zmp_y_m={g.zmp_y_m}, single_support_s="
                f"{g.single_support_s}, double_support_s={g.double_support_s}, "
                f"hip_width_m={robot.hip_width_m:.4g}, com_height_m="
                f"{robot.com_height_m:.4f} and com_above_hip_m="
                f"{robot.com_above_hip_m:.4g}"
            )


def hip_to_sole(
    config: Config,
    design: StepDesign,
    boundaries: Sequence[tuple[_Point, _Point, _Point]],
) -> list[float]:
    """Each leg's hip-to-sole distance at a single support's boundaries [m].

    Args:
        config: the robot's figures (CoM height, ``com_above_hip_m``).
        design: the single support (its support sole).
        boundaries: per boundary, the CoM (x, y) in the world (2,), the other sole's
            center (3,), and the half hip width across the pelvis (2,), world [m].
    """
    robot = config.robot
    hip_z = robot.com_height_m - robot.com_above_hip_m
    side = _side(design.support)
    out = []
    for com, other_foot, across in boundaries:  # in floats: a few 3-vectors, called per step
        for foot, foot_side in ((design.sole_world, side), (other_foot, -side)):
            dx = float(com[0]) + foot_side * float(across[0]) - float(foot[0])
            dy = float(com[1]) + foot_side * float(across[1]) - float(foot[1])
            dz = hip_z - float(foot[2])
            out.append(math.sqrt(dx * dx + dy * dy + dz * dz))
    return out
