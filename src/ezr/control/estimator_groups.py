"""The estimator kernel's inputs and outputs, in named groups (numba takes namedtuples).

:class:`~ezr.control.estimator.Estimator` builds them once: the posture (:class:`Posture`,
views of its MjData), the model's fixed numbers (:class:`EstimatorModel`), the state
(:class:`EstimatorState`) and the outputs (:class:`EstimateArrays`, the arrays of its
:class:`~ezr.control.estimator.Estimate`); the sensors (:class:`Sensors`) every tick.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

__all__ = ["O_C", "O_EXT", "O_SIZE", "O_STARTED", "O_V", "EstimateArrays", "EstimatorModel",
           "EstimatorState", "Posture", "Sensors"]  # fmt: skip

_FloatArray = NDArray[np.float64]
_IntArray = NDArray[np.int64]
_BoolArray = NDArray[np.bool_]

#: Slots of the estimator's observer state: CoM (2), its velocity (2), started flag, the
#: external force's acceleration (2).
O_C, O_V, O_STARTED, O_EXT = 0, 2, 4, 5
#: Length of the observer's state vector.
O_SIZE = 7


class Posture(NamedTuple):
    """The controller's model's forward kinematics, pelvis at the origin (MjData arrays).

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


class Sensors(NamedTuple):
    """One tick's sensor readings and the plan's CoM offset acceleration.

    Attributes:
        ft_force: (2, 3) each ankle F/T sensor's force, its site's axes [N].
        ft_torque: (2, 3) its torque [N·m].
        imu_accel: (3,) the IMU's specific force, pelvis axes [m/s²].
        offset_acc: (2,) the plan's horizontal acceleration of the CoM relative to the
            pelvis, world [m/s²] (with the IMU's, the CoM's measured acceleration).
    """

    ft_force: _FloatArray
    ft_torque: _FloatArray
    imu_accel: _FloatArray
    offset_acc: _FloatArray


class EstimatorModel(NamedTuple):
    """The model's indices and the estimator's constants.

    Attributes:
        sole_sites: (2,) the sole center sites.
        ft_sites: (2,) the F/T sensor sites.
        foot_bodies: (2,) the feet's bodies (below the sensors).
        pelvis_body: the pelvis body (carries the IMU).
        ankle_joints: (2, 2) per foot the ankle (roll, pitch) joints.
        foot_mass: (2,) the feet's mass below the sensors [kg].
        gravity: g [m/s²].
        contact_force_n: the normal force above which a foot is in contact [N].
        dt: the control period [s].
        omega: the pendulum's ω [1/s].
        l1: the observer's position gain [1/s].
        l2: its velocity gain [1/s²].
        half_length_m: the soles' half length [m].
        half_width_m: their half width [m].
        pivot_force_n: the load above which a foot's anchor moves to its CoP [N].
        external_force_s: the external force estimate's time constant (0: the
            accelerometer alone) [s].
        mass_kg: the robot's mass [kg].
    """

    sole_sites: _IntArray
    ft_sites: _IntArray
    foot_bodies: _IntArray
    pelvis_body: int
    ankle_joints: _IntArray
    foot_mass: _FloatArray
    gravity: float
    contact_force_n: float
    dt: float
    omega: float
    l1: float
    l2: float
    half_length_m: float
    half_width_m: float
    pivot_force_n: float
    external_force_s: float
    mass_kg: float


class EstimatorState(NamedTuple):
    """The estimator's state, updated in place.

    Attributes:
        anchor: (2, 3) per foot the world point of its sole that stays on the floor [m].
        point: (2, 2) that point in its sole's axes, from the sole's center [m].
        was: (2,) per foot whether it was anchored on the last tick.
        obs: (O_SIZE,) the observer's state (the ``O_*`` slots).
    """

    anchor: _FloatArray
    point: _FloatArray
    was: _BoolArray
    obs: _FloatArray


class EstimateArrays(NamedTuple):
    """The outputs (:class:`~ezr.control.estimator.Estimate`'s arrays), written in place."""

    contact: _BoolArray
    normal_force: _FloatArray
    pelvis: _FloatArray
    sole: _FloatArray
    com_kinematic: _FloatArray
    foot_cop: _FloatArray
    zmp: _FloatArray
    ankle_axes: _FloatArray
    sole_tilt: _FloatArray
    sole_yaw: _FloatArray
    com: _FloatArray
    com_vel: _FloatArray
    dcm: _FloatArray
