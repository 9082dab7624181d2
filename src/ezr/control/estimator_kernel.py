"""The estimator's per-tick arithmetic, compiled (:mod:`ezr.control.estimator` says why).

One 1 ms tick is a few hundred scalar operations on 2- and 3-vectors; written as numpy
calls each costs a microsecond of interpreter and array overhead. :func:`estimate` does
the same arithmetic in scalar loops under numba; MuJoCo's forward kinematics of the
controller's model stays outside. Its inputs come in the named groups of
:mod:`ezr.control.estimator_groups` (one-element record arrays; the helpers take their
records, ``group[0]``, and read fields by name).

Index conventions: foot 0 is the left, 1 the right.
"""

from __future__ import annotations

import math
from typing import TypeAlias

import numba
import numpy as np
from numpy.typing import NDArray

from ezr.control.estimator_groups import O_C, O_EXT, O_STARTED, O_V, Posture

__all__ = ["estimate"]

_FloatArray = NDArray[np.float64]
_BoolArray = NDArray[np.bool_]
_Group = NDArray[np.void]
#: A group's record (``group[0]``): :data:`~ezr.control.estimator_groups.SENSORS_DTYPE`,
#: ``MODEL_DTYPE``, ``STATE_DTYPE`` or ``ESTIMATE_DTYPE``.
Sensors: TypeAlias = np.record
EstimatorModel: TypeAlias = np.record
EstimatorState: TypeAlias = np.record
EstimateArrays: TypeAlias = np.record


@numba.njit(cache=True)
def _imu_acceleration(
    posture: Posture, sensors: Sensors, pelvis_body: int
) -> _FloatArray:  # pragma: no cover
    """(2,) the CoM's horizontal acceleration the IMU and the plan give, world [m/s²]."""
    accel = np.empty(2)
    rot = posture.xmat[pelvis_body]  # the pelvis's (and the IMU's) orientation
    imu = sensors.imu_accel
    for a in range(2):  # the specific force's horizontal part is the acceleration's
        accel[a] = (rot[3 * a] * imu[0] + rot[3 * a + 1] * imu[1]
                    + rot[3 * a + 2] * imu[2] + sensors.offset_acc[a])  # fmt: skip
    return accel


@numba.njit(cache=True)
def _floor_wrenches(
    posture: Posture, sensors: Sensors, model: EstimatorModel
) -> tuple[_FloatArray, _FloatArray, _FloatArray]:  # pragma: no cover - compiled
    """The floor's force and torque on each foot at its sensor, world axes, and f_z.

    The F/T wrench negated, less the foot's own weight below the sensor.
    """
    f_floor = np.empty((2, 3))
    tau_floor = np.empty((2, 3))
    fz = np.empty(2)
    site_xmat, site_xpos = posture.site_xmat, posture.site_xpos
    for i in range(2):
        ft = model.ft_sites[i]
        w = -model.foot_mass[i] * model.gravity  # the foot's weight, along z
        for a in range(3):
            f = 0.0
            t = 0.0
            for b in range(3):
                f += site_xmat[ft, 3 * a + b] * sensors.ft_force[i, b]
                t += site_xmat[ft, 3 * a + b] * sensors.ft_torque[i, b]
            f_floor[i, a] = -f
            tau_floor[i, a] = -t
        f_floor[i, 2] -= w
        # τ_floor = -τ - (r × weight), r = foot CoM - sensor, weight = (0, 0, w)
        rx = posture.subtree_com[model.foot_bodies[i], 0] - site_xpos[ft, 0]
        ry = posture.subtree_com[model.foot_bodies[i], 1] - site_xpos[ft, 1]
        tau_floor[i, 0] -= ry * w
        tau_floor[i, 1] += rx * w
        fz[i] = f_floor[i, 2]
    return f_floor, tau_floor, fz


@numba.njit(cache=True)
def _external_acceleration(
    accel: _FloatArray,
    f_floor: _FloatArray,
    loaded: _BoolArray,
    model: EstimatorModel,
    obs: _FloatArray,
) -> None:  # pragma: no cover - compiled
    """Replace ``accel`` by the floor's force over the mass plus the external force's.

    The floor's horizontal forces on the loaded feet are the CoM's acceleration times the
    mass, but for a push; what the accelerometer reads beyond them, low-pass filtered, is
    the push's (the rest is the pelvis shaking on the legs).
    """
    tau_ext, mass, dt = model.external_force_s, model.mass_kg, model.dt
    for a in range(2):
        floor = 0.0
        for i in range(2):
            if loaded[i]:
                floor += f_floor[i, a] / mass
        obs[O_EXT + a] += (accel[a] - floor - obs[O_EXT + a]) * min(dt / tau_ext, 1.0)
        accel[a] = floor + obs[O_EXT + a]


@numba.njit(cache=True)
def _anchored_feet(
    loaded: _BoolArray, fz: _FloatArray, state: EstimatorState
) -> tuple[_BoolArray, _FloatArray]:  # pragma: no cover - compiled
    """Which feet place the pelvis this tick, and their weights."""
    was, obs = state.was, state.obs
    use = loaded.copy()
    weights = np.empty(2)
    for i in range(2):  # a foot touching down has no anchor yet: it takes no weight
        weights[i] = fz[i] if loaded[i] and was[i] else 0.0
    if not (loaded[0] or loaded[1]) and obs[O_STARTED] == 0.0:
        for i in range(2):  # before the first load is read: where the robot was put down
            use[i] = was[i]
            weights[i] = 1.0 if was[i] else 0.0
    return use, weights


@numba.njit(cache=True)
def _anchored_points(
    posture: Posture, model: EstimatorModel, use: _BoolArray, point: _FloatArray
) -> _FloatArray:  # pragma: no cover - compiled
    """(2, 3) each foot's anchored point relative to the pelvis, world axes [m]."""
    rel = np.empty((2, 3))
    for i in range(2):
        if not use[i]:  # a foot off the floor lands on its sole's center first
            point[i, 0] = 0.0
            point[i, 1] = 0.0
        s = model.sole_sites[i]
        for a in range(3):
            rel[i, a] = (posture.site_xpos[s, a] + posture.site_xmat[s, 3 * a] * point[i, 0]
                         + posture.site_xmat[s, 3 * a + 1] * point[i, 1])  # fmt: skip
    return rel


@numba.njit(cache=True)
def _place_pelvis(
    posture: Posture,
    model: EstimatorModel,
    state: EstimatorState,
    rel: _FloatArray,
    weights: _FloatArray,
    accel: _FloatArray,
    pelvis: _FloatArray,
) -> None:  # pragma: no cover - compiled
    """The pelvis position that puts the anchored feet's points on their anchors."""
    anchor, obs, dt = state.anchor, state.obs, model.dt
    total = weights[0] + weights[1]
    if total > 0.0:
        for a in range(3):
            s = 0.0
            for i in range(2):
                s += weights[i] * (anchor[i, a] - rel[i, a])
            pelvis[a] = s / total
    elif obs[O_STARTED] != 0.0:
        # No anchored foot carries the robot: it is off the floor (or its one loaded foot
        # just touched down). Its CoM moves on as the observer predicts, and the pelvis
        # goes with it; a foot that lands takes its anchor from there.
        for a in range(2):
            pelvis[a] = (obs[O_C + a] + obs[O_V + a] * dt + 0.5 * accel[a] * dt * dt
                         - posture.subtree_com[model.pelvis_body, a])  # fmt: skip


@numba.njit(cache=True)
def _move_anchors(
    state: EstimatorState,
    use: _BoolArray,
    weights: _FloatArray,
    rel: _FloatArray,
    pelvis: _FloatArray,
) -> None:  # pragma: no cover - compiled
    """Anchor the feet that touch down; the lighter of two loaded feet follows."""
    anchor, was = state.anchor, state.was
    for i in range(2):
        if use[i] and not was[i]:
            for a in range(3):
                anchor[i, a] = pelvis[a] + rel[i, a]
            anchor[i, 2] = anchor[1 - i, 2] if use[1 - i] else 0.0
    if use[0] and use[1]:  # the foot that carries less follows the one that carries more
        minor = 0 if weights[0] < weights[1] else 1
        for a in range(2):
            anchor[minor, a] = pelvis[a] + rel[minor, a]


@numba.njit(cache=True)
def _feet_cops(
    posture: Posture,
    model: EstimatorModel,
    anchor: _FloatArray,
    loaded: _BoolArray,
    f_floor: _FloatArray,
    tau_floor: _FloatArray,
    fz: _FloatArray,
    out: EstimateArrays,
) -> None:  # pragma: no cover - compiled
    """Each loaded foot's center of pressure on the floor plane, and the ZMP [m]."""
    site_xpos, pelvis, foot_cop, zmp = posture.site_xpos, out.pelvis, out.foot_cop, out.zmp
    floor_z = 0.5 * (anchor[0, 2] + anchor[1, 2])
    wz = 0.0
    zx = 0.0
    zy = 0.0
    for i in range(2):
        ft = model.ft_sites[i]
        if loaded[i]:
            h = pelvis[2] + site_xpos[ft, 2] - floor_z
            foot_cop[i, 0] = (
                pelvis[0] + site_xpos[ft, 0] - (tau_floor[i, 1] + h * f_floor[i, 0]) / fz[i]
            )
            foot_cop[i, 1] = (
                pelvis[1] + site_xpos[ft, 1] + (tau_floor[i, 0] - h * f_floor[i, 1]) / fz[i]
            )
            wz += fz[i]
            zx += fz[i] * foot_cop[i, 0]
            zy += fz[i] * foot_cop[i, 1]
        else:
            foot_cop[i, 0] = np.nan
            foot_cop[i, 1] = np.nan
    if wz > 0.0:
        zmp[0] = zx / wz
        zmp[1] = zy / wz
    else:
        zmp[0] = np.nan
        zmp[1] = np.nan


@numba.njit(cache=True)
def _pivot_anchors(
    posture: Posture,
    model: EstimatorModel,
    state: EstimatorState,
    use: _BoolArray,
    loaded: _BoolArray,
    fz: _FloatArray,
    out: EstimateArrays,
) -> None:  # pragma: no cover - compiled
    """Move the anchor of each foot that carries the robot to its center of pressure.

    A foot that carries the robot turns about its center of pressure (it rolls onto its
    toe or pivots on a corner): the point of its sole there is the one that stays put.
    Its anchor moves to that point, by the two points' difference in the sole's axes (on
    a flat foot, which does not turn, every point stays put).
    """
    site_xmat, sole, foot_cop = posture.site_xmat, out.sole, out.foot_cop
    anchor, point = state.anchor, state.point
    half_x, half_y = model.half_length_m, model.half_width_m
    for i in range(2):
        if not (use[i] and loaded[i] and fz[i] > model.pivot_force_n):
            continue
        s = model.sole_sites[i]
        d0 = foot_cop[i, 0] - sole[i, 0]
        d1 = foot_cop[i, 1] - sole[i, 1]
        d2 = anchor[i, 2] - sole[i, 2]
        u0 = site_xmat[s, 0] * d0 + site_xmat[s, 3] * d1 + site_xmat[s, 6] * d2
        u1 = site_xmat[s, 1] * d0 + site_xmat[s, 4] * d1 + site_xmat[s, 7] * d2
        u0 = min(max(u0, -half_x), half_x) - point[i, 0]
        u1 = min(max(u1, -half_y), half_y) - point[i, 1]
        for a in range(2):
            anchor[i, a] += site_xmat[s, 3 * a] * u0 + site_xmat[s, 3 * a + 1] * u1
        point[i, 0] += u0
        point[i, 1] += u1


@numba.njit(cache=True)
def _sole_frames(
    posture: Posture, model: EstimatorModel, out: EstimateArrays
) -> None:  # pragma: no cover
    """The ankle axes, the soles' tilt and their headings, from the posture."""
    site_xmat = posture.site_xmat
    for i in range(2):
        for j in range(2):  # joint (roll, pitch) → column; world x, y → row
            axis = model.ankle_joints[i, j]
            out.ankle_axes[i, 0, j] = posture.xaxis[axis, 0]
            out.ankle_axes[i, 1, j] = posture.xaxis[axis, 1]
        # The sole's normal (the site's z axis, the third column of its rotation) gives
        # its rotation about world x and y.
        s = model.sole_sites[i]
        nx, ny, nz = site_xmat[s, 2], site_xmat[s, 5], site_xmat[s, 8]
        out.sole_tilt[i, 0] = math.atan2(-ny, nz)
        out.sole_tilt[i, 1] = math.atan2(nx, nz)
        # Its heading: where its x axis points, seen from above.
        out.sole_yaw[i] = math.atan2(site_xmat[s, 3], site_xmat[s, 0])


@numba.njit(cache=True)
def _observe(
    model: EstimatorModel, obs: _FloatArray, accel: _FloatArray, out: EstimateArrays
) -> None:  # pragma: no cover - compiled
    """The Luenberger observer of ``c̈ = a``, corrected by the kinematic CoM; the DCM."""
    com_kinematic, dt = out.com_kinematic, model.dt
    if obs[O_STARTED] == 0.0:
        obs[O_C] = com_kinematic[0]
        obs[O_C + 1] = com_kinematic[1]
        obs[O_STARTED] = 1.0
    for a in range(2):
        c = obs[O_C + a]
        v = obs[O_V + a]
        c += v * dt + 0.5 * accel[a] * dt * dt
        v += accel[a] * dt
        r = com_kinematic[a] - c
        c += model.l1 * dt * r
        v += model.l2 * dt * r
        obs[O_C + a] = c
        obs[O_V + a] = v
        out.com[a] = c
        out.com_vel[a] = v
        out.dcm[a] = c + v / model.omega
    out.com[2] = com_kinematic[2]


@numba.njit(cache=True)
def estimate(
    site_xpos: _FloatArray,
    site_xmat: _FloatArray,
    subtree_com: _FloatArray,
    xaxis: _FloatArray,
    xmat: _FloatArray,
    sensors_group: _Group,
    model_group: _Group,
    state_group: _Group,
    out_group: _Group,
) -> None:  # pragma: no cover - compiled
    """One estimator update from the posture (pelvis at the origin) and the F/T wrenches.

    Args:
        site_xpos: (nsite, 3) the posture's site positions, the
            :class:`~ezr.control.estimator_groups.Posture`'s fields (MjData's arrays) [m].
        site_xmat: (nsite, 9) its site orientations.
        subtree_com: (nbody, 3) its subtree CoMs [m].
        xaxis: (njnt, 3) its joint axes.
        xmat: (nbody, 9) its body orientations.
        sensors_group: (1,) the tick's sensors (``SENSORS_DTYPE``).
        model_group: (1,) the model (``MODEL_DTYPE``).
        state_group: (1,) the state (``STATE_DTYPE``), updated.
        out_group: (1,) gets the estimate (``ESTIMATE_DTYPE``,
            :class:`~ezr.control.estimator.Estimate`).

    The steps are the module docstring's of :mod:`ezr.control.estimator`: contact, leg
    odometry, ZMP, observer.
    """
    posture = Posture(site_xpos, site_xmat, subtree_com, xaxis, xmat)
    sensors, model = sensors_group[0], model_group[0]
    state, out = state_group[0], out_group[0]
    accel = _imu_acceleration(posture, sensors, model.pelvis_body)
    f_floor, tau_floor, fz = _floor_wrenches(posture, sensors, model)
    loaded = np.empty(2, dtype=np.bool_)
    for i in range(2):
        loaded[i] = fz[i] > model.contact_force_n
        out.contact[i] = loaded[i]
        out.normal_force[i] = fz[i]
    if model.external_force_s > 0.0:
        _external_acceleration(accel, f_floor, loaded, model, state.obs)
    use, weights = _anchored_feet(loaded, fz, state)
    rel = _anchored_points(posture, model, use, state.point)
    _place_pelvis(posture, model, state, rel, weights, accel, out.pelvis)
    _move_anchors(state, use, weights, rel, out.pelvis)
    for i in range(2):
        state.was[i] = use[i]
        for a in range(3):
            out.sole[i, a] = out.pelvis[a] + posture.site_xpos[model.sole_sites[i], a]
    for a in range(3):
        out.com_kinematic[a] = out.pelvis[a] + posture.subtree_com[model.pelvis_body, a]
    _feet_cops(posture, model, state.anchor, loaded, f_floor, tau_floor, fz, out)
    _pivot_anchors(posture, model, state, use, loaded, fz, out)
    _sole_frames(posture, model, out)
    _observe(model, state.obs, accel, out)
