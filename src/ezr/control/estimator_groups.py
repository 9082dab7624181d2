"""The estimator kernel's inputs and outputs, in named groups: one-element record arrays.

:class:`~ezr.control.estimator.Estimator` builds them once: the model's fixed numbers
(:data:`MODEL_DTYPE`), the state (:data:`STATE_DTYPE`), the outputs
(:data:`ESTIMATE_DTYPE`, whose fields :class:`~ezr.control.estimator.Estimate`'s arrays
view) and the sensors' buffer (:data:`SENSORS_DTYPE`, filled every tick); the posture
(:class:`Posture`) is its MjData's arrays. Each group is a one-element record array
(:mod:`ezr.control.groups` says why); flags are ``uint8`` fields (numba's records hold
no ``bool`` arrays), viewed as ``bool`` in Python.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

__all__ = ["ESTIMATE_DTYPE", "MODEL_DTYPE", "O_C", "O_EXT", "O_SIZE", "O_STARTED", "O_V",
           "SENSORS_DTYPE", "STATE_DTYPE", "Posture"]  # fmt: skip

_FloatArray = NDArray[np.float64]

#: Slots of the estimator's observer state: CoM (2), its velocity (2), started flag, the
#: external force's acceleration (2).
O_C, O_V, O_STARTED, O_EXT = 0, 2, 4, 5
#: Length of the observer's state vector.
O_SIZE = 7


class Posture(NamedTuple):
    """The controller's model's forward kinematics, pelvis at the origin (MjData arrays).

    Built inside the compiled kernel from its arguments (a namedtuple costs nothing
    there, only at a call from Python).

    Attributes:
        site_xpos: (nsite, 3) site positions relative to the pelvis, world axes [m].
        site_xmat: (nsite, 9) site orientations, row-major.
        subtree_com: (nbody, 3) subtree CoMs relative to the pelvis [m].
        xaxis: (njnt, 3) joint axes, world axes.
        xmat: (nbody, 9) body orientations, row-major.
    """

    site_xpos: _FloatArray
    site_xmat: _FloatArray
    subtree_com: _FloatArray
    xaxis: _FloatArray
    xmat: _FloatArray


#: One tick's sensor readings and the plan's CoM offset acceleration:
#: ``ft_force`` (2, 3) each ankle F/T sensor's force, its site's axes [N];
#: ``ft_torque`` (2, 3) its torque [N·m]; ``imu_accel`` (3,) the IMU's specific force,
#: pelvis axes [m/s²]; ``offset_acc`` (2,) the plan's horizontal acceleration of the CoM
#: relative to the pelvis, world [m/s²] (with the IMU's, the CoM's measured acceleration).
SENSORS_DTYPE = np.dtype(
    [("ft_force", np.float64, (2, 3)), ("ft_torque", np.float64, (2, 3)),
     ("imu_accel", np.float64, (3,)), ("offset_acc", np.float64, (2,))],
    align=True,
)  # fmt: skip

#: The model's indices and the estimator's constants: ``sole_sites`` (2,) the sole center
#: sites; ``ft_sites`` (2,) the F/T sensor sites; ``foot_bodies`` (2,) the feet's bodies
#: (below the sensors); ``pelvis_body`` the pelvis body (carries the IMU);
#: ``ankle_joints`` (2, 2) per foot the ankle (roll, pitch) joints; ``foot_mass`` (2,) the
#: feet's mass below the sensors [kg]; ``gravity`` g [m/s²]; ``contact_force_n`` the
#: normal force above which a foot is in contact [N]; ``dt`` the control period [s];
#: ``omega`` the pendulum's ω [1/s]; ``l1`` the observer's position gain [1/s]; ``l2`` its
#: velocity gain [1/s²]; ``half_length_m``, ``half_width_m`` the soles' half length and
#: width [m]; ``pivot_force_n`` the load above which a foot's anchor moves to its CoP
#: [N]; ``external_force_s`` the external force estimate's time constant (0: the
#: accelerometer alone) [s]; ``mass_kg`` the robot's mass [kg].
MODEL_DTYPE = np.dtype(
    [("sole_sites", np.int64, (2,)), ("ft_sites", np.int64, (2,)),
     ("foot_bodies", np.int64, (2,)), ("pelvis_body", np.int64),
     ("ankle_joints", np.int64, (2, 2)), ("foot_mass", np.float64, (2,))]
    + [(name, np.float64) for name in (
        "gravity", "contact_force_n", "dt", "omega", "l1", "l2", "half_length_m",
        "half_width_m", "pivot_force_n", "external_force_s", "mass_kg")],
    align=True,
)  # fmt: skip

#: The estimator's state, updated in place: ``anchor`` (2, 3) per foot the world point of
#: its sole that stays on the floor [m]; ``point`` (2, 2) that point in its sole's axes,
#: from the sole's center [m]; ``obs`` (O_SIZE,) the observer's state (the ``O_*``
#: slots); ``was`` (2,) per foot whether it was anchored on the last tick (a flag).
STATE_DTYPE = np.dtype(
    [("anchor", np.float64, (2, 3)), ("point", np.float64, (2, 2)),
     ("obs", np.float64, (O_SIZE,)), ("was", np.uint8, (2,))],
    align=True,
)  # fmt: skip

#: The outputs, written in place (the arrays of
#: :class:`~ezr.control.estimator.Estimate`, which gives each one's unit and shape);
#: ``contact`` (2,) is a flag.
ESTIMATE_DTYPE = np.dtype(
    [("normal_force", np.float64, (2,)), ("pelvis", np.float64, (3,)),
     ("sole", np.float64, (2, 3)), ("com_kinematic", np.float64, (3,)),
     ("foot_cop", np.float64, (2, 2)), ("zmp", np.float64, (2,)),
     ("ankle_axes", np.float64, (2, 2, 2)), ("sole_tilt", np.float64, (2, 2)),
     ("sole_yaw", np.float64, (2,)), ("com", np.float64, (3,)), ("com_vel", np.float64, (2,)),
     ("dcm", np.float64, (2,)), ("contact", np.uint8, (2,))],
    align=True,
)  # fmt: skip
