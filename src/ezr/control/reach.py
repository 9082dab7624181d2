"""The online IK within the legs' reach: corrections scaled back until they solve."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ezr.control.records import Reference
from ezr.errors import KinematicsError, SimulationError
from ezr.robots.ik_protocol import InverseKinematics

__all__ = ["IK_TRIES", "solve_within_reach"]

_FloatArray = NDArray[np.float64]

#: Halvings of the corrections' share when the online IK cannot reach their target.
IK_TRIES = 4


def solve_within_reach(
    ik: InverseKinematics,
    ref: Reference,
    k: int,
    com: _FloatArray,
    soles: _FloatArray,
    yaw: _FloatArray | None,
    normal_force: _FloatArray,
    q0: _FloatArray,
    b0: _FloatArray | None,
    scale: _FloatArray,
) -> tuple[_FloatArray, _FloatArray]:
    """The online IK of tick ``k``, its corrections scaled back to what the legs reach.

    The plan's posture at the tick is reachable (the offline IK solved it), and so
    is that posture moved as a whole onto the foot that carries the robot (the
    support foot; in double support the one more loaded, ``normal_force``): that foot
    stays where it is. When the corrected targets (``com``, ``soles``: (2, 3) left and
    right [m]; ``yaw``: (3,) headings [rad] or None) are not reachable (a footstep
    adjustment or CoM correction past the legs' reach, a knee straight), the largest
    share ``s`` of the corrections, ``moved plan + s (target - moved plan)``, that
    solves is found by bisection (:data:`IK_TRIES` halvings) and written to
    ``scale[0]``: the walk goes on, to a fall if it must, as on a robot, instead of
    ending in an exception. ``q0``, ``b0``: the last tick's joints and pelvis. The soles
    keep their planned pitches.

    Raises:
        SimulationError: not even the moved plan solves from the last tick's posture.
    """
    scale[0] = 1.0
    pitch = None if ref.pitch is None else ref.pitch[k]
    try:
        return ik.solve_sample(com, soles[0], soles[1], q0, b0, yaw=yaw, pitch=pitch)
    except KinematicsError as exc:
        error = exc
    support = int(ref.support[k])
    if support == 0:
        carrier = 0 if normal_force[0] >= normal_force[1] else 1
    else:
        carrier = support - 1
    feet = (ref.foot_left[k], ref.foot_right[k])
    shift = soles[carrier] - feet[carrier]
    plan = (ref.com[k] + shift, feet[0] + shift, feet[1] + shift)
    target = (com, soles[0], soles[1])
    low, high = 0.0, 1.0
    best = None
    for _ in range(IK_TRIES):
        share = 0.5 * (low + high)
        try:
            c, left, right = (p + share * (t - p) for p, t in zip(plan, target, strict=True))
            best = ik.solve_sample(c, left, right, q0, b0, yaw=yaw, pitch=pitch)
            low = share
        except KinematicsError:
            high = share
    if best is None:
        try:
            best = ik.solve_sample(plan[0], plan[1], plan[2], q0, b0, yaw=yaw, pitch=pitch)
        except KinematicsError:
            raise SimulationError(f"DCM stabilizer at t={ref.t[k]:.3f} s: {error}") from None
    scale[0] = low
    return best
