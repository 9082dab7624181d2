"""Where the feet and the robot ended up against the plan and the estimate.

One row per touch-down (:func:`landings`, :func:`footstep_metrics`), the heading at the
end (:func:`heading_error`), and the stabilizer's estimates against the simulator's
truth and the CoM against the stabilizer's moved plan (:func:`stabilizer_errors`).

A touch-down is the end of a planned single support: the swing foot lands. Its landed
pose is read at the end of the double support that follows (the foot then carries load
and has settled; for the last step, at the end of the walk), against the plan's pose of
that foot at the same time, and against that pose shifted by the stabilizer's footstep
adjustment (its ``foot_offset`` at the touch-down), so that what the controller chose to
move and what it failed to reach are reported apart.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ezr.pattern import SUPPORT_DOUBLE, SUPPORT_LEFT
from ezr.planning.frames import quat_yaw, wrap_angle

__all__ = [
    "LANDING_COLUMNS",
    "footstep_metrics",
    "heading_error",
    "landings",
    "stabilizer_errors",
]

_FloatArray = NDArray[np.float64]

#: Columns of the :func:`landings` table.
LANDING_COLUMNS = (
    "t_touchdown_s", "foot", "planned_x_m", "planned_y_m", "planned_yaw_rad",
    "offset_x_m", "offset_y_m", "landed_x_m", "landed_y_m", "landed_yaw_rad",
)  # fmt: skip


def landings(
    t: _FloatArray,
    support: NDArray[np.int64],
    sole_pos: _FloatArray,
    sole_mat: _FloatArray,
    feet_ref: tuple[_FloatArray, _FloatArray],
    yaw_ref: _FloatArray | None,
    foot_offset: _FloatArray | None,
    walked_s: float,
) -> _FloatArray:
    """(S, 10) the touch-downs before ``walked_s``, columns :data:`LANDING_COLUMNS`.

    Args:
        t: (M,) control times [s].
        support: (M,) planned support codes (0 double, 1 left, 2 right).
        sole_pos: (M, 2, 3) measured sole centers, left and right, world [m].
        sole_mat: (M, 2, 9) measured sole frames (row-major).
        feet_ref: (M, 3) each, the planned left and right sole centers [m].
        yaw_ref: (M, 3) planned headings (pelvis, left, right) [rad], None if all 0.
        foot_offset: (M, 2, 2) the stabilizer's footstep offsets (left, right) [m].
        walked_s: the walk's end, or its fall [s].
    """
    rows = []
    ends = np.flatnonzero((support[:-1] != SUPPORT_DOUBLE) & (support[1:] == SUPPORT_DOUBLE))
    for e in ends:
        foot = 1 if support[e] == SUPPORT_LEFT else 0  # the swing foot: the other one
        after = np.flatnonzero(support[e + 1 :] != SUPPORT_DOUBLE)
        read = e + after[0] if after.size else t.shape[0] - 1
        if t[read] > walked_s:
            break
        planned = feet_ref[foot][read, :2]
        planned_yaw = 0.0 if yaw_ref is None else float(yaw_ref[read, 1 + foot])
        offset = np.zeros(2) if foot_offset is None else foot_offset[e + 1, foot]
        landed = sole_pos[read, foot, :2]
        mat = sole_mat[read, foot]
        landed_yaw = math.atan2(mat[3], mat[0])
        rows.append([t[e + 1], 1 + foot, *planned, planned_yaw, *np.nan_to_num(offset),
                     *landed, landed_yaw])  # fmt: skip
    return np.array(rows, dtype=float).reshape(-1, len(LANDING_COLUMNS))


def footstep_metrics(table: _FloatArray) -> dict[str, Any]:
    """Landed against planned soles: RMS and largest position error, largest yaw error.

    ``footstep_error_*`` measure against the plan; ``footstep_adjusted_error_*``
    against the plan shifted by the stabilizer's footstep adjustment. None without a
    touch-down.
    """
    if table.shape[0] == 0:
        keys = ("footstep_error_rms_m", "footstep_error_max_m", "footstep_adjusted_error_rms_m",
                "footstep_adjusted_error_max_m", "footstep_yaw_error_max_deg")  # fmt: skip
        return dict.fromkeys(keys)
    planned, offset, landed = table[:, 2:4], table[:, 5:7], table[:, 7:9]
    err = np.linalg.norm(landed - planned, axis=1)
    adjusted = np.linalg.norm(landed - planned - offset, axis=1)
    yaw = np.abs(wrap_angle(table[:, 9] - table[:, 4]))
    return {
        "footstep_error_rms_m": float(np.sqrt(np.mean(err**2))),
        "footstep_error_max_m": float(err.max()),
        "footstep_adjusted_error_rms_m": float(np.sqrt(np.mean(adjusted**2))),
        "footstep_adjusted_error_max_m": float(adjusted.max()),
        "footstep_yaw_error_max_deg": float(np.degrees(yaw.max())),
    }


def heading_error(qpos: _FloatArray, planned: float) -> float:
    """The pelvis heading of ``qpos`` (its free joint's quaternion) minus ``planned`` [deg].

    Wrapped to [−180°, 180°).
    """
    heading = float(quat_yaw(*qpos[3:7]))
    return math.degrees(float(wrap_angle(heading - planned)))


def stabilizer_errors(
    t: _FloatArray,
    com: _FloatArray,
    com_ref: _FloatArray,
    sole_left_z: float,
    sole_right_z: float,
    gravity: float,
    control: dict[str, _FloatArray],
) -> dict[str, float | None]:
    """Horizontal RMS of the stabilizer's estimates against the truth, and of its plan [m].

    ``estimator_com_rms_m`` and ``estimator_dcm_rms_m`` (the truth's DCM ``c + ċ/ω``,
    ``ω`` of the plan's mean CoM height over the soles), and ``com_adjusted_rms_error_m``:
    the CoM against the plan as the stabilizer's footstep adjustment and landing follow
    moved it (``com_rms_error_m`` is against the plan as planned). None without a
    stabilizer.
    """
    est = control.get("com_estimated")
    dcm = control.get("dcm")
    keys = ("estimator_com_rms_m", "estimator_dcm_rms_m", "com_adjusted_rms_error_m")
    if est is None or dcm is None or t.shape[0] < 3:
        return dict.fromkeys(keys)
    dt = float(t[1] - t[0])
    z = float(np.mean(com_ref[:, 2] - 0.5 * (sole_left_z + sole_right_z)))
    omega = np.sqrt(gravity / z)
    truth = com[:, :2] + np.gradient(com[:, :2], dt, axis=0) / omega
    ok = np.isfinite(est[:, 0]) & np.isfinite(dcm[:, 0])
    com_err = est[ok, :2] - com[ok, :2]
    dcm_err = dcm[ok] - truth[ok]
    adjusted = control.get("com_adjusted")
    adjusted_rms = None
    if adjusted is not None:
        n = min(adjusted.shape[0], com.shape[0])
        err = com[:n, :2] - adjusted[:n]
        err = err[np.isfinite(err[:, 0])]
        adjusted_rms = float(np.sqrt(np.mean(np.sum(err**2, axis=1)))) if err.size else None
    return {
        "estimator_com_rms_m": float(np.sqrt(np.mean(np.sum(com_err**2, axis=1)))),
        "estimator_dcm_rms_m": float(np.sqrt(np.mean(np.sum(dcm_err**2, axis=1)))),
        "com_adjusted_rms_error_m": adjusted_rms,
    }
