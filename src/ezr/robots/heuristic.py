"""The paper's IK heuristic (17): MARI-3's 13 joints from six free ones.

Both hip yaws and the waist are zero, ``q_hip_roll + q_ankle_roll = 0`` and
``q_hip_pitch + q_knee + q_ankle_pitch = 0`` in each leg, so the feet stay parallel to
the pelvis; ``Q = [q2 q3 q5 q8 q9 q11]`` (right hip roll, hip pitch, ankle pitch, then
the left ones) remain. Turning, each hip yaw is set to its sole's yaw relative to the
pelvis instead: the hip yaw is the first joint of its leg and turns it about the
pelvis's vertical, so the two sums still keep that sole level, turned by the hip yaw.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ezr.errors import KinematicsError
from ezr.robots.ik_kernel import _FREE, _expand_rows

__all__ = ["HEURISTIC_MAP", "expand_heuristic", "reduce_heuristic"]

_FloatArray = NDArray[np.float64]


def _heuristic_map() -> _FloatArray:
    h = np.zeros((13, 6))
    for leg, base in ((0, 0), (1, 6)):
        roll, hip, ankle = 3 * leg, 3 * leg + 1, 3 * leg + 2
        h[base + 1, roll] = 1.0  # hip roll
        h[base + 5, roll] = -1.0  # ankle roll = -hip roll
        h[base + 2, hip] = 1.0  # hip pitch
        h[base + 4, ankle] = 1.0  # ankle pitch
        h[base + 3, hip] = -1.0  # knee = -(hip pitch + ankle pitch)
        h[base + 3, ankle] = -1.0
    h.setflags(write=False)
    return h


#: (13, 6) linear map dq13/dQ of the heuristic (17): ``q13 = HEURISTIC_MAP @ Q``.
HEURISTIC_MAP: _FloatArray = _heuristic_map()


def expand_heuristic(q6: ArrayLike, hip_yaw: ArrayLike = (0.0, 0.0)) -> _FloatArray:
    """Joint angles of all 13 joints from the six free ones under the heuristic (17).

    Args:
        q6: (6,) ``Q = [q2 q3 q5 q8 q9 q11]`` [rad].
        hip_yaw: (2,) right and left hip yaw [rad]: each sole's yaw relative to the
            pelvis (0 for straight walking).

    Returns:
        (13,) joint angles in model joint order [rad]; hip yaws as given, the waist 0,
        each ankle roll is minus its hip roll (exactly) and each knee is minus the sum of
        its hip and ankle pitch.
    """
    q6 = np.asarray(q6, dtype=float)
    if q6.shape != (6,):
        raise KinematicsError(f"q6 has shape {q6.shape}: expected (6,)")
    yaw = np.asarray(hip_yaw, dtype=float)
    if yaw.shape != (2,):
        raise KinematicsError(f"hip_yaw has shape {yaw.shape}: expected (2,) (right, left)")
    target = np.zeros(10)
    target[6:8] = yaw
    return _expand_rows(q6[None, :], target[None, :])[0]


def reduce_heuristic(q13: ArrayLike) -> _FloatArray:
    """The six free joint angles ``Q`` of a 13-joint configuration (inverse of (17)).

    Args:
        q13: (13,) joint angles in model joint order [rad].

    Returns:
        (6,) ``Q = [q2 q3 q5 q8 q9 q11]`` [rad] (the hip yaws and the waist are not in it).
    """
    q13 = np.asarray(q13, dtype=float)
    if q13.shape != (13,):
        raise KinematicsError(f"q13 has shape {q13.shape}: expected (13,)")
    return q13[list(_FREE)].copy()
