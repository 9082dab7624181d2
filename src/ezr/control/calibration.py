"""The controller's model's CoM, calibrated in the walk's first double support.

A link's CoM a few millimetres off in the controller's model is a lean the plan does not
know of. On stiff servos the ankles carry it; on soft ones (the G1 at its vendor's
gains) the feed-forward torques, computed on the model, are off by ``m g δ`` at the
ankles (1-2 N·m: 2-3° of a 40 N·m/rad ankle servo) and hold the robot off its real
balance. Measured (``g1``, hardware profile, seeds 3 and 5, which the links' CoM
errors fell): both walk with the feed-forward torques of the true model, and with those
of the nominal model whose root CoM is moved by the robot's true offset.

What can be measured while both feet carry the robot and its angular momentum is small:
the floor's ZMP is where the real CoM's pendulum puts it, ``p = c + δ − (z/g) c̈``, so
``δ = p − c + (z/g) c̈`` with ``p`` the measured ZMP (F/T), ``c`` the estimated CoM of
the model and the mean ``c̈`` the change of estimated velocity over the ticks averaged.
:class:`ComCalibration` averages ``δ`` over the ticks of a window of the first double
support (from :data:`SETTLE_S`) on which both feet carry the robot: a foot too lightly
loaded to count leaves the ZMP to the other (off by its share), and the mean ``c̈`` is
taken over the same ticks, each run's change of velocity over its length (the G1's
hardware draw 3 leans onto one foot for 54 of its 700 ticks: with the whole window's
acceleration its offset was (−0.60, +1.01) mm from the true one, with its runs'
(−0.41, −0.07) mm). Then the controller takes a model whose root body's CoM moves the
robot's by ``δ`` (:meth:`ComCalibration.calibrated`), for its feed-forward torques and
the load split, taken over :data:`RAMP_S`. The estimate is left as it is: the plan and
the IK are the nominal model's, whose posture puts the model's CoM on the plan; a
corrected estimate reads the offset as a DCM error the ankles alone must carry (seed 3
then fell at 4.4 s instead of walking on to 7.9 s).
"""

from __future__ import annotations

import copy
import math
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ezr.errors import SimulationError

if TYPE_CHECKING:
    import mujoco

    from ezr.control.estimator import Estimate
    from ezr.control.records import Reference

__all__ = ["RAMP_S", "SETTLE_S", "ComCalibration"]

_FloatArray = NDArray[np.float64]
#: The window starts this long after the walk does: the feet's contacts settle first.
SETTLE_S = 0.2
#: The torques of the calibrated model are taken over this long after the window.
RAMP_S = 0.2


class ComCalibration:
    """The CoM offset of the robot against the controller's model (module docstring).

    Args:
        ref: the plan at the control ticks.
        window_s: how long the offset is averaged, from :data:`SETTLE_S` on [s].
        com_height_m: the pendulum's height ``z`` [m].

    Raises:
        SimulationError: the window does not end within the plan's first double support.

    Attributes:
        offset: (2,) the measured offset ``δ`` [m] (zero until the window ends).
        done: whether the window has ended.
    """

    def __init__(self, ref: Reference, window_s: float, com_height_m: float) -> None:
        dt = float(ref.t[1] - ref.t[0])
        self.first = round(SETTLE_S / dt)
        self.last = self.first + max(round(window_s / dt), 1)
        moving = np.flatnonzero(np.asarray(ref.support) != 0)
        ds_end = int(moving[0]) if moving.size else ref.t.shape[0]
        if self.last > ds_end:
            raise SimulationError(
                f"stabilizer com_calibration_s={window_s} ends at "
                f"{SETTLE_S + window_s:.3f} s, after the first double support "
                f"({ds_end * dt:.3f} s): use at most {ds_end * dt - SETTLE_S:.3f} s"
            )
        self._z_over_g = com_height_m / ref.gravity
        self._dt = dt
        self._sum = np.zeros(2)
        self._count = 0
        # The window's runs of ticks on both feet: their velocity changes and lengths.
        self._run: tuple[int, _FloatArray] | None = None  # the open run's first tick, ċ
        self._last: tuple[int, _FloatArray] = (0, np.zeros(2))  # its latest tick, ċ
        self._dv = np.zeros(2)
        self._ticks = 0
        self.offset = np.zeros(2)
        self.done = False

    def __call__(self, k: int, est: Estimate) -> bool:
        """Take tick ``k``'s estimate; whether the window ended at this tick.

        When it has, :attr:`offset` holds the measured offset and the caller gives its
        model the offset (:meth:`calibrated`).
        """
        if self.done:
            return False
        if self.first <= k < self.last:
            zmp = est.zmp
            if (est.contact[0] and est.contact[1] and math.isfinite(zmp[0])
                    and math.isfinite(zmp[1])):  # fmt: skip
                self._sum += zmp - est.com[:2]
                self._count += 1
                if self._run is None:
                    self._run = (k, est.com_vel.copy())
                self._last = (k, est.com_vel.copy())
            else:
                self._close_run()
        if k < self.last - 1:
            return False
        self._close_run()
        if self._count:
            # The mean c̈ over the ticks averaged: each run's change of velocity over its
            # length (one run, the whole window, where both feet carry the robot).
            mean_acc = self._dv / (self._ticks * self._dt) if self._ticks else 0.0
            self.offset = self._sum / self._count + self._z_over_g * mean_acc
        self.done = True
        return True

    def _close_run(self) -> None:
        if self._run is not None:
            (start, v_start), (end, v_end) = self._run, self._last
            self._dv += v_end - v_start
            self._ticks += end - start
            self._run = None

    def calibrated(self, model: mujoco.MjModel, root_xmat: _FloatArray) -> mujoco.MjModel:
        """A copy of ``model`` whose root body's CoM moves the robot's by :attr:`offset`.

        ``root_xmat``: (9,) the root body's orientation now (world from body), through
        which the horizontal offset is written in the body's frame.
        """
        import mujoco

        out = copy.deepcopy(model)
        root = int(model.jnt_bodyid[0])
        total = float(mujoco.mj_getTotalmass(model))
        shift = np.array([self.offset[0], self.offset[1], 0.0]) * total / model.body_mass[root]
        out.body_ipos[root] += np.asarray(root_xmat, dtype=float).reshape(3, 3).T @ shift
        return out
