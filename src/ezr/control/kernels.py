"""The controller's per-tick arithmetic, compiled: estimator, DCM feedback, foot control.

One 1 ms tick is a few hundred scalar operations on 2- and 3-vectors; written as numpy
calls each costs a microsecond of interpreter and array overhead, so the tick cost
~500 µs in Python. These kernels do the same arithmetic in scalar loops under numba
(:mod:`ezr.control.estimator` and :mod:`ezr.control.dcm` say what each step means);
MuJoCo's forward kinematics of the controller's model and the compiled IK stay outside.

Index conventions: foot 0 is the left, 1 the right; support codes 0 double, 1 left,
2 right (as in :mod:`ezr.pattern`).
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numpy.typing import NDArray

__all__ = ["O_SIZE", "S_DELTA_C", "S_DELTA_V", "S_INTEGRAL", "S_SWING_DZ", "S_Z_DIFF", "T_SIZE",
           "clamp", "estimate", "feedback", "foot_damping", "step_adjust"]  # fmt: skip

_FloatArray = NDArray[np.float64]

#: Slots of the stabilizer's state vector.
S_INTEGRAL, S_DELTA_C, S_DELTA_V, S_Z_DIFF, S_SWING_DZ, S_SWING_FOOT = 0, 2, 4, 6, 7, 8
#: Slots of the estimator's observer state: CoM (2), its velocity (2), started flag, the
#: external force's acceleration (2).
O_C, O_V, O_STARTED, O_EXT = 0, 2, 4, 5
#: Length of the observer's state vector.
O_SIZE = 7


@numba.njit(cache=True)
def estimate(
    site_xpos: _FloatArray,
    site_xmat: _FloatArray,
    subtree_com: _FloatArray,
    xaxis: _FloatArray,
    ids: NDArray[np.int64],
    ft_force: _FloatArray,
    ft_torque: _FloatArray,
    foot_mass: _FloatArray,
    xmat: _FloatArray,
    imu_accel: _FloatArray,
    offset_acc: _FloatArray,
    consts: _FloatArray,
    anchor: _FloatArray,
    point: _FloatArray,
    was: NDArray[np.bool_],
    obs: _FloatArray,
    contact: NDArray[np.bool_],
    normal_force: _FloatArray,
    pelvis: _FloatArray,
    sole: _FloatArray,
    com_kinematic: _FloatArray,
    foot_cop: _FloatArray,
    zmp: _FloatArray,
    ankle_axes: _FloatArray,
    sole_tilt: _FloatArray,
    sole_yaw: _FloatArray,
    com: _FloatArray,
    com_vel: _FloatArray,
    dcm: _FloatArray,
) -> None:  # pragma: no cover - compiled
    """One estimator update from the posture (pelvis at the origin) and the F/T wrenches.

    ``ids``: sole sites (2), F/T sites (2), foot bodies (2), pelvis body, ankle joints
    (left roll, pitch, right roll, pitch). ``xmat``: the bodies' orientations;
    ``imu_accel``: the IMU's specific force, pelvis axes; ``offset_acc``: the plan's
    horizontal acceleration of the CoM relative to the pelvis, world [m/s²] (their sum in
    world axes is the CoM's measured acceleration). ``consts``: gravity, contact
    threshold [N], dt, ω, observer gains l1, l2, the soles' half length and half width,
    the load above which a foot's anchor moves to its center of pressure [N], the time
    constant of the external force's estimate (0: the accelerometer alone) [s], the
    robot's mass [kg].
    ``anchor`` (per foot, the world point of its sole that stays on the floor),
    ``point`` (that point in its sole's axes, from the sole's center), ``was`` and
    ``obs`` are the estimator's state, updated; the rest are the outputs
    (:class:`~ezr.control.estimator.Estimate`).
    """
    g, threshold, dt, om, l1, l2 = consts[0], consts[1], consts[2], consts[3], consts[4], consts[5]
    half_x, half_y = consts[6], consts[7]
    accel = np.empty(2)
    rot = xmat[ids[6]]  # the pelvis's (and the IMU's) orientation
    for a in range(2):  # the specific force's horizontal part is the acceleration's
        accel[a] = (rot[3 * a] * imu_accel[0] + rot[3 * a + 1] * imu_accel[1]
                    + rot[3 * a + 2] * imu_accel[2] + offset_acc[a])  # fmt: skip
    f_floor = np.empty((2, 3))
    tau_floor = np.empty((2, 3))
    fz = np.empty(2)
    for i in range(2):
        ft = ids[2 + i]
        w = -foot_mass[i] * g  # the foot's weight, along z
        for a in range(3):
            f = 0.0
            t = 0.0
            for b in range(3):
                f += site_xmat[ft, 3 * a + b] * ft_force[i, b]
                t += site_xmat[ft, 3 * a + b] * ft_torque[i, b]
            f_floor[i, a] = -f
            tau_floor[i, a] = -t
        f_floor[i, 2] -= w
        # τ_floor = -τ - (r × weight), r = foot CoM - sensor, weight = (0, 0, w)
        rx = subtree_com[ids[4 + i], 0] - site_xpos[ft, 0]
        ry = subtree_com[ids[4 + i], 1] - site_xpos[ft, 1]
        tau_floor[i, 0] -= ry * w
        tau_floor[i, 1] += rx * w
        fz[i] = f_floor[i, 2]
    loaded = np.empty(2, dtype=np.bool_)
    for i in range(2):
        loaded[i] = fz[i] > threshold
        contact[i] = loaded[i]
        normal_force[i] = fz[i]
    tau_ext, mass = consts[9], consts[10]
    if tau_ext > 0.0:
        # The floor's horizontal forces on the loaded feet are the CoM's acceleration
        # times the mass, but for a push; what the accelerometer reads beyond them, low-
        # pass filtered, is the push's (the rest is the pelvis shaking on the legs).
        for a in range(2):
            floor = 0.0
            for i in range(2):
                if loaded[i]:
                    floor += f_floor[i, a] / mass
            obs[O_EXT + a] += (accel[a] - floor - obs[O_EXT + a]) * min(dt / tau_ext, 1.0)
            accel[a] = floor + obs[O_EXT + a]
    use = loaded.copy()
    weights = np.empty(2)
    for i in range(2):  # a foot touching down has no anchor yet: it takes no weight
        weights[i] = fz[i] if loaded[i] and was[i] else 0.0
    if not (loaded[0] or loaded[1]) and obs[O_STARTED] == 0.0:
        for i in range(2):  # before the first load is read: where the robot was put down
            use[i] = was[i]
            weights[i] = 1.0 if was[i] else 0.0
    rel = np.empty((2, 3))  # each foot's anchored point, relative to the pelvis
    for i in range(2):
        if not use[i]:  # a foot off the floor lands on its sole's center first
            point[i, 0] = 0.0
            point[i, 1] = 0.0
        s = ids[i]
        for a in range(3):
            rel[i, a] = (site_xpos[s, a] + site_xmat[s, 3 * a] * point[i, 0]
                         + site_xmat[s, 3 * a + 1] * point[i, 1])  # fmt: skip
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
                         - subtree_com[ids[6], a])  # fmt: skip
    for i in range(2):
        if use[i] and not was[i]:
            for a in range(3):
                anchor[i, a] = pelvis[a] + rel[i, a]
            anchor[i, 2] = anchor[1 - i, 2] if use[1 - i] else 0.0
    if use[0] and use[1]:  # the foot that carries less follows the one that carries more
        minor = 0 if weights[0] < weights[1] else 1
        for a in range(2):
            anchor[minor, a] = pelvis[a] + rel[minor, a]
    for i in range(2):
        was[i] = use[i]
        for a in range(3):
            sole[i, a] = pelvis[a] + site_xpos[ids[i], a]
    for a in range(3):
        com_kinematic[a] = pelvis[a] + subtree_com[ids[6], a]
    floor_z = 0.5 * (anchor[0, 2] + anchor[1, 2])
    wz = 0.0
    zx = 0.0
    zy = 0.0
    for i in range(2):
        ft = ids[2 + i]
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
    for i in range(2):
        # A foot that carries the robot turns about its center of pressure (it rolls
        # onto its toe or pivots on a corner): the point of its sole there is the one
        # that stays put. Its anchor moves to that point, by the two points' difference
        # in the sole's axes (on a flat foot, which does not turn, every point stays put).
        if not (use[i] and loaded[i] and fz[i] > consts[8]):
            continue
        s = ids[i]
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
    if wz > 0.0:
        zmp[0] = zx / wz
        zmp[1] = zy / wz
    else:
        zmp[0] = np.nan
        zmp[1] = np.nan
    for i in range(2):
        for j in range(2):  # joint (roll, pitch) → column; world x, y → row
            axis = ids[7 + 2 * i + j]
            ankle_axes[i, 0, j] = xaxis[axis, 0]
            ankle_axes[i, 1, j] = xaxis[axis, 1]
        # The sole's normal (the site's z axis, the third column of its rotation) gives
        # its rotation about world x and y.
        nx, ny, nz = site_xmat[ids[i], 2], site_xmat[ids[i], 5], site_xmat[ids[i], 8]
        sole_tilt[i, 0] = math.atan2(-ny, nz)
        sole_tilt[i, 1] = math.atan2(nx, nz)
        # Its heading: where its x axis points, seen from above.
        sole_yaw[i] = math.atan2(site_xmat[ids[i], 3], site_xmat[ids[i], 0])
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
        c += l1 * dt * r
        v += l2 * dt * r
        obs[O_C + a] = c
        obs[O_V + a] = v
        com[a] = c
        com_vel[a] = v
        dcm[a] = c + v / om
    com[2] = com_kinematic[2]


@numba.njit(cache=True)
def _cross(o: _FloatArray, a: _FloatArray, b: _FloatArray) -> float:  # pragma: no cover
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])


@numba.njit(cache=True)
def _in_sole(
    cx: float, cy: float, dx: float, dy: float, yaw: float, hx: float, hy: float
) -> tuple[float, float]:  # pragma: no cover - compiled
    """The point of a level sole box nearest ``(cx + dx, cy + dy)``.

    The box is centered at ``(cx, cy)``, of half length ``hx`` and half width ``hy``,
    turned by ``yaw`` about the vertical: the offset is clipped in the sole's axes.
    """
    c, s = math.cos(yaw), math.sin(yaw)
    u = min(max(c * dx + s * dy, -hx), hx)
    v = min(max(-s * dx + c * dy, -hy), hy)
    return cx + c * u - s * v, cy + s * u + c * v


@numba.njit(cache=True)
def clamp(
    point: _FloatArray,
    centers: _FloatArray,
    half: _FloatArray,
    support: int,
    yaw: _FloatArray,
) -> _FloatArray:  # pragma: no cover - compiled
    """The point of the support feet's convex hull nearest ``point`` (itself inside).

    ``support``: 0 both feet, 1 the left, 2 the right; ``half`` the soles' half length
    and width, ``yaw`` (2,) their headings (level boxes turned about the vertical).
    """
    out = np.empty(2)
    if support != 0:
        f = 0 if support == 1 else 1
        out[0], out[1] = _in_sole(centers[f, 0], centers[f, 1], point[0] - centers[f, 0],
                                  point[1] - centers[f, 1], yaw[f], half[0], half[1])  # fmt: skip
        return out
    corners = np.empty((8, 2))
    n = 0
    for f in range(2):
        c, s = math.cos(yaw[f]), math.sin(yaw[f])
        for sx, sy in ((-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)):
            corners[n, 0] = centers[f, 0] + c * sx * half[0] - s * sy * half[1]
            corners[n, 1] = centers[f, 1] + s * sx * half[0] + c * sy * half[1]
            n += 1
    pts = np.empty((8, 2))  # sorted by x, then y (insertion sort)
    for i in range(8):
        j = i
        while j > 0 and (pts[j - 1, 0] > corners[i, 0] or (
                pts[j - 1, 0] == corners[i, 0] and pts[j - 1, 1] > corners[i, 1])):  # fmt: skip
            pts[j] = pts[j - 1]
            j -= 1
        pts[j] = corners[i]
    hull = np.empty((16, 2))  # Andrew's monotone chain, counter-clockwise
    m = 0
    for i in range(8):
        while m >= 2 and _cross(hull[m - 2], hull[m - 1], pts[i]) <= 0.0:
            m -= 1
        hull[m] = pts[i]
        m += 1
    low = m + 1
    for i in range(6, -1, -1):
        while m >= low and _cross(hull[m - 2], hull[m - 1], pts[i]) <= 0.0:
            m -= 1
        hull[m] = pts[i]
        m += 1
    m -= 1  # the last point repeats the first
    inside = True
    for i in range(m):
        a = hull[i]
        b = hull[(i + 1) % m]
        if (b[0] - a[0]) * (point[1] - a[1]) - (b[1] - a[1]) * (point[0] - a[0]) < 0.0:
            inside = False
            break
    if inside:
        out[0], out[1] = point[0], point[1]
        return out
    best = math.inf
    for i in range(m):
        a = hull[i]
        b = hull[(i + 1) % m]
        abx, aby = b[0] - a[0], b[1] - a[1]
        s = ((point[0] - a[0]) * abx + (point[1] - a[1]) * aby) / max(abx * abx + aby * aby,
                                                                      1e-18)  # fmt: skip
        s = min(max(s, 0.0), 1.0)
        qx, qy = a[0] + s * abx, a[1] + s * aby
        d = math.hypot(point[0] - qx, point[1] - qy)
        if d < best:
            best = d
            out[0], out[1] = qx, qy
    return out


@numba.njit(cache=True)
def feedback(
    k: int,
    support: int,
    dcm: _FloatArray,
    com_est: _FloatArray,
    sole_est: _FloatArray,
    sole_yaw: _FloatArray,
    normal_force: _FloatArray,
    dcm_ref: _FloatArray,
    zmp_ref: _FloatArray,
    com_ref: _FloatArray,
    foot_left: _FloatArray,
    foot_right: _FloatArray,
    shrunk: _FloatArray,
    gains: _FloatArray,
    clearance: _FloatArray,
    state: _FloatArray,
    desired: _FloatArray,
    com_cmd: _FloatArray,
    soles: _FloatArray,
) -> None:  # pragma: no cover - compiled
    """DCM feedback, the CoM correction and the foot heights of tick ``k``.

    The corrected ZMP is clamped to the support soles at their estimated centers
    (``sole_est``) and headings (``sole_yaw``). ``gains``: k, k_i, max CoM offset, force
    gain, force recovery time, max height offset, swing gain, dt, ω, landing time
    constant, landing speed limit;
    ``clearance`` the landing clearance per tick [m]. ``state`` (the
    ``S_*`` slots) is updated; outputs: ``desired`` (the corrected ZMP), ``com_cmd``
    (the commanded CoM) and ``soles`` (the commanded sole centers, left and right).
    """
    kd, ki, max_c, kf, t_force, max_h = gains[0], gains[1], gains[2], gains[3], gains[4], gains[5]
    k_swing, dt, om, t_land, v_land = gains[6], gains[7], gains[8], gains[9], gains[10]
    e0 = dcm[0] - dcm_ref[k, 0]
    e1 = dcm[1] - dcm_ref[k, 1]
    want = np.empty(2)
    want[0] = zmp_ref[k, 0] + (1.0 + kd / om) * e0 + ki * state[S_INTEGRAL]
    want[1] = zmp_ref[k, 1] + (1.0 + kd / om) * e1 + ki * state[S_INTEGRAL + 1]
    centers = sole_est[:, :2]
    clamped = clamp(want, centers, shrunk, support, sole_yaw)
    if clamped[0] == want[0] and clamped[1] == want[1]:  # no wind-up while saturated
        state[S_INTEGRAL] += e0 * dt
        state[S_INTEGRAL + 1] += e1 * dt
    desired[0], desired[1] = clamped[0], clamped[1]
    for a in range(2):
        dp = desired[a] - zmp_ref[k, a]
        deviation = com_est[a] - com_ref[k, a]  # measured, not the commanded Δc
        state[S_DELTA_V + a] += om * om * (deviation - dp) * dt
        state[S_DELTA_C + a] += state[S_DELTA_V + a] * dt
    norm = math.hypot(state[S_DELTA_C], state[S_DELTA_C + 1])
    if norm > max_c:
        for a in range(2):
            state[S_DELTA_C + a] *= max_c / norm
            state[S_DELTA_V + a] = 0.0
    for a in range(3):
        soles[0, a] = foot_left[k, a]
        soles[1, a] = foot_right[k, a]
    rate = 0.0
    if support == 0:
        ax, ay = centers[0, 0] - centers[1, 0], centers[0, 1] - centers[1, 1]
        share = ((desired[0] - centers[1, 0]) * ax + (desired[1] - centers[1, 1]) * ay) / (
            ax * ax + ay * ay)  # fmt: skip
        share = min(max(share, 0.0), 1.0)
        total = normal_force[0] + normal_force[1]
        wanted = (2.0 * share - 1.0) * total  # f_left - f_right wanted
        rate = kf * (wanted - (normal_force[0] - normal_force[1]))
    z_diff = state[S_Z_DIFF] + (rate - state[S_Z_DIFF] / t_force) * dt
    z_diff = min(max(z_diff, -max_h), max_h)
    state[S_Z_DIFF] = z_diff
    soles[0, 2] -= 0.5 * z_diff
    soles[1, 2] += 0.5 * z_diff
    dz = state[S_SWING_DZ]
    if support != 0:
        stance = 0 if support == 1 else 1
        swing = 1 - stance
        planned = soles[swing, 2] - soles[stance, 2] + clearance[k]
        measured = sole_est[swing, 2] - sole_est[stance, 2] - dz
        dz += k_swing * dt * (planned - measured - dz)
        dz = min(max(dz, -max_h), max_h)
        soles[swing, 2] += dz
        state[S_SWING_FOOT] = swing
    else:  # the foot that swung comes down on the floor within a few ticks, not fast
        cap = v_land * dt
        dz -= min(max(dz / t_land * dt, -cap), cap)
        soles[int(state[S_SWING_FOOT]), 2] += dz
    state[S_SWING_DZ] = dz
    for a in range(3):
        com_cmd[a] = com_ref[k, a]
    com_cmd[0] += state[S_DELTA_C]
    com_cmd[1] += state[S_DELTA_C + 1]


@numba.njit(cache=True)
def foot_damping(
    k: int,
    support: int,
    contact: NDArray[np.bool_],
    normal_force: _FloatArray,
    foot_cop: _FloatArray,
    sole_est: _FloatArray,
    sole_yaw: _FloatArray,
    ankle_axes: _FloatArray,
    sole_tilt: _FloatArray,
    desired: _FloatArray,
    zmp_ref: _FloatArray,
    shrunk: _FloatArray,
    gains: _FloatArray,
    ankle: _FloatArray,
    ankle_col: NDArray[np.int64],
    ctrl: _FloatArray,
    torque: _FloatArray,
) -> None:  # pragma: no cover - compiled
    """Foot damping on the loaded support feet, levelling of the others; into ``ctrl``.

    ``gains``: D, recovery time T, max ankle offset, dt, the scale of D in double
    support, the levelling gain. ``ankle`` (2, 2) is the state (rotation about world x,
    y per foot), ``torque`` (2, 2) the measured ankle torques out (NaN for a foot not
    under foot damping). A foot off the floor is turned level, ``δθ̇ = -k θ`` with ``θ``
    its sole's measured rotation (``sole_tilt``): when the support foot rolls onto an
    edge the whole robot turns with it, and the swing foot would land on its own edge.
    Any other foot (with a levelling gain of 0, one in the air too) lets its offset
    decay, ``δθ̇ = -δθ / T``. In double support each foot's share of the ZMP correction
    is kept inside its sole, turned by its heading (``sole_yaw``).
    """
    damping, t_rec, max_a, dt, ds_scale = gains[0], gains[1], gains[2], gains[3], gains[4]
    k_level = gains[5]
    for i in range(2):
        r0 = 0.0
        r1 = 0.0
        torque[i, 0] = np.nan
        torque[i, 1] = np.nan
        supports = support == 0 or (support == 1 and i == 0) or (support == 2 and i == 1)
        airborne = not contact[i] and k_level > 0.0
        if airborne:  # level it
            ankle[i, 0] = min(max(ankle[i, 0] - k_level * sole_tilt[i, 0] * dt, -max_a), max_a)
            ankle[i, 1] = min(max(ankle[i, 1] - k_level * sole_tilt[i, 1] * dt, -max_a), max_a)
        elif contact[i] and supports:
            cx, cy = sole_est[i, 0], sole_est[i, 1]
            if support == 0:  # each foot takes the correction's shift
                tx, ty = _in_sole(cx, cy, desired[0] - zmp_ref[k, 0], desired[1] - zmp_ref[k, 1],
                                  sole_yaw[i], shrunk[0], shrunk[1])  # fmt: skip
            else:
                tx, ty = desired[0], desired[1]
            fz = normal_force[i]
            # Floor torque about the sole center, τ = (y f_z, -x f_z) of the CoP offset.
            tau0 = (foot_cop[i, 1] - cy) * fz
            tau1 = -(foot_cop[i, 0] - cx) * fz
            torque[i, 0] = tau0
            torque[i, 1] = tau1
            d = damping * ds_scale if support == 0 else damping
            r0 = (tau0 - (ty - cy) * fz) / d
            r1 = (tau1 + (tx - cx) * fz) / d
        if not airborne:
            ankle[i, 0] = min(max(ankle[i, 0] + (r0 - ankle[i, 0] / t_rec) * dt, -max_a), max_a)
            ankle[i, 1] = min(max(ankle[i, 1] + (r1 - ankle[i, 1] / t_rec) * dt, -max_a), max_a)
        a0, a1 = ankle[i, 0], ankle[i, 1]
        # World rotation (x, y) → ankle (roll, pitch) joint offsets: solve axes · o = a.
        m00, m01 = ankle_axes[i, 0, 0], ankle_axes[i, 0, 1]
        m10, m11 = ankle_axes[i, 1, 0], ankle_axes[i, 1, 1]
        det = m00 * m11 - m01 * m10
        if det != 0.0:
            ctrl[ankle_col[2 * i]] += (m11 * a0 - m01 * a1) / det
            ctrl[ankle_col[2 * i + 1]] += (m00 * a1 - m10 * a0) / det


#: Slots of the step adjustment's state vector: each foot's horizontal offset (left x,
#: y, right x, y), the swing offset's velocity and acceleration, the plan offset the
#: phase starts from and the one it goes to, the CoM reference offset, the last support,
#: the filtered adjustment.
T_FOOT, T_VEL, T_ACC, T_FROM, T_TO, T_COM, T_SUPPORT, T_NEED = 0, 4, 6, 8, 10, 12, 14, 15
#: Length of the step adjustment's state vector.
T_SIZE = 17
#: Columns of the step adjustment's timing table: time into the phase, the phase's
#: length, the length of the double support after a single support, and the share of
#: the new foot's offset a double support ends on (1, or 0.5 for the last one).
P_ELAPSED, P_LENGTH, P_NEXT_DS, P_END_SHARE = 0, 1, 2, 3


@numba.njit(cache=True)
def _dcm_share(omega: float, length: float, elapsed: float) -> float:  # pragma: no cover
    """The DCM's share of a ZMP offset ramped in over a double support (0 to 1).

    The ZMP offset ramps linearly from 0 at the start of a double support of ``length``
    to 1 at its end and stays; the DCM that agrees with it, ``ξ(t) = ∫ ω e^{-ω(s-t)}
    p(s) ds``, is this share of the offset ``elapsed`` into the double support (negative:
    before it).
    """
    if length <= 0.0:
        return math.exp(omega * elapsed) if elapsed < 0.0 else 1.0
    if elapsed < 0.0:
        return (1.0 - math.exp(-omega * length)) / (omega * length) * math.exp(omega * elapsed)
    rest = max(length - elapsed, 0.0)
    decay = math.exp(-omega * rest)
    a = elapsed / length
    return a * (1.0 - decay) + ((1.0 - decay) / omega - rest * decay) / length + decay


@numba.njit(cache=True)
def step_adjust(
    k: int,
    support: int,
    dcm: _FloatArray,
    sole_est: _FloatArray,
    dcm_ref: _FloatArray,
    zmp_ref: _FloatArray,
    com_ref: _FloatArray,
    foot_left: _FloatArray,
    foot_right: _FloatArray,
    timing: _FloatArray,
    shrunk: _FloatArray,
    gains: _FloatArray,
    state: _FloatArray,
    out_dcm: _FloatArray,
    out_zmp: _FloatArray,
    out_com: _FloatArray,
    out_left: _FloatArray,
    out_right: _FloatArray,
) -> None:  # pragma: no cover - compiled
    """Footstep adjustment: move the landing foot by what the ankles cannot absorb.

    ``gains``: ω, dt, largest forward/backward and outward adjustment, largest inward
    one, dead band, the ankles' share of the sole, the time before touch-down after which
    the landing spot is fixed, the adjustment's filter time constant, the longest double
    support the step's share ``β`` is counted over [s]. ``state`` (the
    ``T_*`` slots) is updated; row ``k`` of the ``out_*`` arrays gets the plan shifted by
    the adjustments so far (see :mod:`ezr.control.dcm`).
    """
    om, dt, max_step, max_in, dead, share, freeze, tau = (
        gains[0], gains[1], gains[2], gains[3], gains[4], gains[5], gains[6], gains[7])  # fmt: skip
    ds_cap = gains[8]
    elapsed, length = timing[k, P_ELAPSED], timing[k, P_LENGTH]
    if support != int(state[T_SUPPORT]):  # a phase begins
        if support != 0:  # single support: the plan so far is the stance foot's offset
            stance = 0 if support == 1 else 1
            for a in range(2):
                state[T_FROM + a] = state[T_FOOT + 2 * stance + a]
                state[T_TO + a] = state[T_FROM + a]
                state[T_VEL + a] = 0.0
                state[T_ACC + a] = 0.0
                state[T_NEED + a] = 0.0
        elif state[T_SUPPORT] > 0.0:  # double support after a step: the foot is down
            swing = 1 if int(state[T_SUPPORT]) == 1 else 0
            for a in range(2):
                state[T_FOOT + 2 * swing + a] = state[T_TO + a]
        state[T_SUPPORT] = support
    if support != 0:
        stance = 0 if support == 1 else 1
        swing = 1 - stance
        left = length - elapsed
        next_ds = timing[k, P_NEXT_DS]
        weight = _dcm_share(om, next_ds, -left)  # the DCM's share of the step now
        if left > freeze:
            grow = math.exp(om * left)
            # ... and at touch-down, over a walking step's double support at most: the
            # walk's last, longer one has the time to leave the rest to the ankles.
            counted = weight if next_ds <= ds_cap else _dcm_share(om, ds_cap, -left)
            beta = counted / math.exp(-om * left)
            outward = 1.0 if swing == 0 else -1.0
            for a in range(2):
                e = dcm[a] - dcm_ref[k, a] - state[T_FROM + a]
                centre = sole_est[stance, a]
                p = zmp_ref[k, a] + state[T_FROM + a]
                room = (centre + shrunk[a] - p) if e > 0.0 else (p - centre + shrunk[a])
                excess = abs(e) * grow - share * max(room, 0.0) * (grow - 1.0)
                need = math.copysign(max(excess - dead, 0.0), e) / beta
                if a == 0:
                    need = min(max(need, -max_step), max_step)
                elif outward > 0.0:
                    need = min(max(need, -max_in), max_step)
                else:
                    need = min(max(need, -max_step), max_in)
                state[T_NEED + a] += (need - state[T_NEED + a]) * min(dt / tau, 1.0)
                state[T_TO + a] = state[T_FROM + a] + state[T_NEED + a]
        for a in range(2):  # minimum-jerk from where the swing offset is to the target
            i = T_FOOT + 2 * swing + a
            x0, v0, a0, xf = state[i], state[T_VEL + a], state[T_ACC + a], state[T_TO + a]
            if left <= dt:
                state[i], state[T_VEL + a], state[T_ACC + a] = xf, 0.0, 0.0
                continue
            if x0 == xf and v0 == 0.0 and a0 == 0.0:
                continue
            t = left
            c3 = (20.0 * (xf - x0) - 12.0 * v0 * t - 3.0 * a0 * t * t) / (2.0 * t**3)
            c4 = (30.0 * (x0 - xf) + 16.0 * v0 * t + 3.0 * a0 * t * t) / (2.0 * t**4)
            c5 = (12.0 * (xf - x0) - 6.0 * v0 * t - a0 * t * t) / (2.0 * t**5)
            h = dt
            state[i] = x0 + v0 * h + 0.5 * a0 * h * h + c3 * h**3 + c4 * h**4 + c5 * h**5
            state[T_VEL + a] = v0 + a0 * h + 3.0 * c3 * h * h + 4.0 * c4 * h**3 + 5.0 * c5 * h**4
            state[T_ACC + a] = a0 + 6.0 * c3 * h + 12.0 * c4 * h * h + 20.0 * c5 * h**3
        ramp = 0.0
    else:
        end = timing[k, P_END_SHARE]
        weight = end * _dcm_share(om, length, elapsed)
        ramp = end * min(elapsed / length, 1.0) if length > 0.0 else end
    for a in range(2):
        step = state[T_TO + a] - state[T_FROM + a]
        xi = state[T_FROM + a] + weight * step
        out_dcm[k, a] = dcm_ref[k, a] + xi
        out_zmp[k, a] = zmp_ref[k, a] + state[T_FROM + a] + ramp * step
        # The CoM that agrees with that DCM: ċ = ω (ξ - c).
        state[T_COM + a] += om * (xi - state[T_COM + a]) * dt
    out_com[k, 0] = com_ref[k, 0] + state[T_COM]
    out_com[k, 1] = com_ref[k, 1] + state[T_COM + 1]
    out_com[k, 2] = com_ref[k, 2]
    for a in range(3):
        out_left[k, a] = foot_left[k, a]
        out_right[k, a] = foot_right[k, a]
    for a in range(2):
        out_left[k, a] += state[T_FOOT + a]
        out_right[k, a] += state[T_FOOT + 2 + a]
