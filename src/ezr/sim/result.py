"""The measurements of one closed-loop run: :class:`SimulationResult` and its metrics."""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ezr.errors import EzrError
from ezr.io import load_npz, save_npz
from ezr.pattern import SUPPORT_DOUBLE, SUPPORT_LEFT, SUPPORT_RIGHT
from ezr.sim.footprints import footstep_metrics, heading_error, stabilizer_errors
from ezr.sim.speed import STEADY_SKIP_STEPS
from ezr.sim.speed import steady_speed as _steady_speed
from ezr.sim.sway import sway_metrics

__all__ = ["METRIC_KEYS", "ZMP_EDGE_BAND_M", "ZMP_EDGE_TOL_M", "SimulationResult"]

#: Numerical tolerance of "the ZMP lies in the support polygon" [m].
ZMP_EDGE_TOL_M = 1e-6
#: A ZMP this close to the polygon's edge means the foot is tipping about it [m].
ZMP_EDGE_BAND_M = 1e-3

#: Keys of :meth:`SimulationResult.metrics`, in this order.
METRIC_KEYS: tuple[str, ...] = (
    "fell", "fall_time_s", "time_walked_s", "distance_m", "planned_distance_m",
    "mean_speed_mps", "steady_speed_mps", "froude", "zmp_inside_support_ratio",
    "zmp_min_margin_m", "zmp_on_edge_ratio", "swing_contact_ratio", "torso_roll_pp_deg",
    "torso_pitch_pp_deg", "torso_roll_max_deg", "torso_pitch_max_deg", "torso_yaw_max_deg",
    "torso_twist_pp_deg", "cop_sweep_lateral_m", "cop_sweep_sagittal_m", "com_rms_error_m",
    "slip_max_m", "foot_tilt_max_deg", "airborne_s", "normal_force_peak_ratio",
    "footstep_error_rms_m", "footstep_error_max_m",
    "footstep_adjusted_error_rms_m", "footstep_adjusted_error_max_m",
    "footstep_yaw_error_max_deg", "heading_error_final_deg", "torque_saturated_ratio",
    "torque_saturated_joint", "iamr_mode", "steps",
    "stabilizer", "profile", "estimator_com_rms_m", "estimator_dcm_rms_m",
    "com_adjusted_rms_error_m", "reach_limited_s",
    "parameters",
)  # fmt: skip


@dataclass
class SimulationResult:
    """Everything measured in one closed-loop run, one row per control step.

    Attributes:
        t: (M,) time [s].
        grf_left: (M,) sum of the contact normal forces between the left foot and the
            floor [N].
        grf_right: (M,) the same for the right foot [N].
        torso_roll: (M,) torso roll angle [rad].
        torso_pitch: (M,) torso pitch angle [rad].
        torso_yaw: (M,) torso yaw angle [rad] (heading; not in the paper's figures).
        com: (M, 3) measured whole-body CoM (``subtree_com`` of the pelvis), world [m].
        com_ref: (M, 3) the pattern's CoM reference, world [m].
        com_support: (M, 3) measured CoM in the support-foot frame (actual sole pose) [m].
        com_ref_support: (M, 3) reference CoM in the planned support-foot frame [m].
        support: (M,) planned support: 0 double, 1 left, 2 right.
        frame_foot: (M,) the foot whose frame the ``*_support`` arrays use: 1 left,
            2 right.
        zmp: (M, 2) measured ZMP (CoP) of the whole robot, world [m]; NaN without
            contact.
        zmp_left: (M, 2) CoP of the left foot's contacts, world [m]; NaN without contact.
        zmp_right: (M, 2) CoP of the right foot's contacts, world [m].
        zmp_ref: (M, 2) the pattern's ZMP reference, world [m].
        zmp_support: (M, 2) measured ZMP in the support-foot frame [m].
        zmp_ref_support: (M, 2) ZMP reference in the planned support-foot frame [m].
        polygon: (M, 8, 2) support polygon, world, counter-clockwise, padded with NaN
            [m]: the support foot's sole rectangle (actual pose) in single support, the
            convex hull of both in double support.
        polygon_support_bounds: (M, 4) x min, x max, y min, y max of the support polygon
            in the support-foot frame [m].
        zmp_margin: (M,) signed distance of the measured ZMP to the polygon's edge,
            positive inside [m]; NaN without contact.
        sole_left: (M, 3) left sole site position, world [m].
        sole_right: (M, 3) right sole site position, world [m].
        slip_left: (M,) horizontal displacement of the left sole since its touch-down
            while it is a planned support foot, NaN while it swings [m].
        slip_right: (M,) the same for the right sole [m].
        foot_tilt: (M,) tilt of the planned support foot's sole from the horizontal, the
            larger of the two feet in double support [rad].
        heading_ref: (M,) the plan's pelvis heading, world, unwrapped [rad].
        landings: (S, 10) one row per touch-down before the end or the fall, columns
            :data:`ezr.sim.footprints.LANDING_COLUMNS` (time, foot, planned pose, the
            stabilizer's footstep offset, landed pose) [s, -, m, rad].
        torque_saturation: (nu,) each actuator's share of the walk (to its end or the
            fall) at 99 % of its force limit or more, actuators in ``meta["actuators"]``.
        qpos: (M, nq) the model's generalized positions (pelvis position, quaternion,
            joint angles in model order) [m, -, rad].
        fell: whether the fall detector stopped the run.
        fall_time: time of the fall [s], None if none.
        meta: ``iamr_mode``, ``steps``, ``parameters`` (the pattern's config),
            ``stabilizer``, ``phases``, ``mass``, ``gravity``, ``t_walk_end``,
            ``timestep``, ``control_dt``, ``fall_reason``, ``video_path``,
            ``wall_time_s``, ``stabilizer_gains``, ``profile``, ``seed``, ``push``.
        control: the stabilizer's internal signals per control step, by name
            (:data:`ezr.control.dcm.LOG_KEYS`); empty without a stabilizer.
    """

    t: NDArray[np.float64]
    grf_left: NDArray[np.float64]
    grf_right: NDArray[np.float64]
    torso_roll: NDArray[np.float64]
    torso_pitch: NDArray[np.float64]
    torso_yaw: NDArray[np.float64]
    com: NDArray[np.float64]
    com_ref: NDArray[np.float64]
    com_support: NDArray[np.float64]
    com_ref_support: NDArray[np.float64]
    support: NDArray[np.int64]
    frame_foot: NDArray[np.int64]
    zmp: NDArray[np.float64]
    zmp_left: NDArray[np.float64]
    zmp_right: NDArray[np.float64]
    zmp_ref: NDArray[np.float64]
    zmp_support: NDArray[np.float64]
    zmp_ref_support: NDArray[np.float64]
    polygon: NDArray[np.float64]
    polygon_support_bounds: NDArray[np.float64]
    zmp_margin: NDArray[np.float64]
    sole_left: NDArray[np.float64]
    sole_right: NDArray[np.float64]
    slip_left: NDArray[np.float64]
    slip_right: NDArray[np.float64]
    foot_tilt: NDArray[np.float64]
    heading_ref: NDArray[np.float64]
    landings: NDArray[np.float64]
    torque_saturation: NDArray[np.float64]
    qpos: NDArray[np.float64]
    fell: bool
    fall_time: float | None
    meta: dict[str, Any] = field(default_factory=dict)
    control: dict[str, NDArray[np.float64]] = field(default_factory=dict)

    def __len__(self) -> int:
        return int(self.t.shape[0])

    @property
    def iamr_mode(self) -> str:
        """The pattern's IAMR mode."""
        return str(self.meta.get("iamr_mode", "unknown"))

    def arrays(self) -> dict[str, NDArray[Any]]:
        """Every array by its name in ``sim.npz`` (the control signals as ``control_<name>``)."""
        out = {
            f.name: getattr(self, f.name)
            for f in dataclasses.fields(self)
            if isinstance(getattr(self, f.name), np.ndarray)
        }
        out.update({f"{_CONTROL}{k}": v for k, v in self.control.items()})
        return out

    def save(self, path: str | Path) -> Path:
        """Write ``sim.npz`` (atomically) and return its path."""
        header = dict(self.meta, fell=self.fell, fall_time=self.fall_time)
        meta = json.dumps(header, sort_keys=True, default=_json_default)
        return save_npz(path, self.arrays(), meta)

    @classmethod
    def load(cls, path: str | Path) -> SimulationResult:
        """Load a ``sim.npz`` written by :meth:`save`.

        Raises:
            EzrError: the file is missing, unreadable or lacks an array.
        """
        names = [f.name for f in dataclasses.fields(cls) if f.name not in _SCALARS]
        arrays, meta = load_npz(path, "simulation", names)
        control = {k[len(_CONTROL) :]: v for k, v in arrays.items() if k.startswith(_CONTROL)}
        fell = bool(meta.pop("fell"))
        fall_time = meta.pop("fall_time")
        return cls(
            **{n: arrays[n] for n in names},
            fell=fell,
            fall_time=None if fall_time is None else float(fall_time),
            meta=meta,
            control=control,
        )

    # ---- evaluation ------------------------------------------------------------------

    def single_support_intervals(self) -> list[tuple[float, float, int]]:
        """The planned single supports as (t_start, t_end, foot) [s], foot 1 left 2 right."""
        out = []
        for phase in self.meta.get("phases", []):
            if phase["kind"] == "single":
                foot = SUPPORT_LEFT if phase["support"] == "left" else SUPPORT_RIGHT
                out.append((float(phase["t_start"]), float(phase["t_end"]), foot))
        return out

    def steady_speed(self, skip: int = STEADY_SKIP_STEPS) -> float | None:
        """The steady gait's speed [m/s] (:func:`ezr.sim.speed.steady_speed`)."""
        fall = self.fall_time if self.fell else None
        singles = [t0 for t0, _, _ in self.single_support_intervals()]
        return _steady_speed(self.t, self.com, self.com_ref, singles, fall, skip)

    def steady_mask(self, steady_from: int = 1) -> NDArray[np.bool_]:
        """(M,) samples of the steady walk.

        From the start of single support number ``steady_from`` (0-based, so 1 is the
        second) to the end of the single support ``steady_from`` places before the last
        (1: the second-to-last). After a fall it ends instead with the last single
        support completed before the fall, leaving the tumble out. Falls back to the
        whole walk (up to the fall) when that is empty (too few steps).
        """
        singles = self.single_support_intervals()
        mask = np.zeros(len(self), dtype=bool)
        if steady_from < 0:
            raise EzrError(f"steady_from={steady_from} must be >= 0")
        if len(singles) > 2 * steady_from:
            t0 = singles[steady_from][0]
            t1 = singles[len(singles) - 1 - steady_from][1]
            if self.fell and self.fall_time is not None:
                done = [end for _, end, _ in singles if end <= self.fall_time]
                t1 = min(t1, done[-1]) if done else t0 - 1.0
            mask = (self.t >= t0) & (self.t <= t1)
        if not mask.any():
            mask = self.t <= float(self.meta.get("t_walk_end", self.t[-1]))
        return mask

    def metrics(self, steady_from: int = 1) -> dict[str, Any]:
        """The run's figures of merit (keys :data:`METRIC_KEYS`).

        Args:
            steady_from: where the steady walk starts for the peak-to-peak torso angles,
                see :meth:`steady_mask`.

        Returns:
            ``fell``, ``fall_time_s`` (None without a fall), ``time_walked_s`` (the walk's
            duration, or the time of the fall), ``distance_m`` (CoM x travelled),
            ``planned_distance_m`` (the plan's CoM x travel), ``mean_speed_mps`` (over the
            whole walk, start and stop included), ``steady_speed_mps``
            (:meth:`steady_speed`: the steady gait's, None with under five steps),
            ``froude`` (``v² / (g L)`` of the steady speed, ``L`` the leg length),
            ``zmp_inside_support_ratio`` (share of single-support samples whose measured
            ZMP lies in the support polygon),
            ``zmp_min_margin_m`` (smallest signed distance over single-support samples,
            negative outside), ``zmp_on_edge_ratio`` (share of single-support samples
            whose ZMP is within :data:`ZMP_EDGE_BAND_M` of the edge: the foot rotates
            about it), ``swing_contact_ratio`` (share of single-support samples in
            which the planned swing foot still touches the floor (any normal force):
            lift-off late or touch-down early; the measured ZMP then lies between the
            feet, outside the planned polygon), ``torso_roll_pp_deg``, ``torso_pitch_pp_deg``
            (peak-to-peak over the steady walk), ``torso_roll_max_deg``,
            ``torso_pitch_max_deg`` (max |angle| over the run), ``torso_yaw_max_deg``
            (largest heading change, unwrapped), ``torso_twist_pp_deg``, ``cop_sweep_*``
            (:mod:`ezr.sim.sway`), ``com_rms_error_m`` (horizontal RMS of response minus
            reference; ``com_adjusted_rms_error_m`` minus the stabilizer's moved one),
            ``slip_max_m``, ``foot_tilt_max_deg`` (largest tilt of a planned support
            foot's sole from the horizontal over the walk, before a fall),
            ``airborne_s`` (time with neither foot on the floor, from the first contact
            to a fall: the robot hopped), ``normal_force_peak_ratio`` (the largest total
            floor normal force on the feet over the robot's weight, before a fall: how
            hard it landed), ``footstep_error_rms_m``, ``footstep_error_max_m`` (landed
            sole centers against the plan, :mod:`ezr.sim.footprints`),
            ``footstep_adjusted_error_rms_m``, ``footstep_adjusted_error_max_m``
            (against the plan shifted by the stabilizer's footstep adjustment),
            ``footstep_yaw_error_max_deg`` (landed sole heading against the plan's),
            ``heading_error_final_deg`` (the pelvis heading at the end of the run
            against the plan's final heading, wrapped to ±180°),
            ``torque_saturated_ratio`` and ``torque_saturated_joint`` (the actuator
            longest at its force limit, and its share of the walk),
            ``iamr_mode``, ``steps``, ``stabilizer``, ``profile``,
            ``estimator_com_rms_m`` and ``estimator_dcm_rms_m`` (horizontal RMS of the
            stabilizer's estimates against the simulator's CoM and DCM ``c + ċ/ω``, the
            ground truth; None without a stabilizer), ``reach_limited_s`` (time, before a
            fall, in which the stabilizer's corrections were scaled back to what the
            legs reach; None without a stabilizer) and ``parameters``.
        """
        walked = self._time_walked()
        walking = self.t <= walked
        dt = float(self.t[1] - self.t[0]) if self.t.size > 1 else 0.0
        err = self.com[:, :2] - self.com_ref[:, :2]
        g = float(self.meta.get("gravity", 9.81))
        planned_heading = float(self.meta.get("planned_heading_final_rad", 0.0))
        soles_z = (self.sole_left[0, 2], self.sole_right[0, 2])
        stabilized = stabilizer_errors(self.t, self.com, self.com_ref, *soles_z, g, self.control)
        return {
            **self._walk_metrics(walked),
            **self._support_metrics(),
            **self._torso_metrics(steady_from),
            **sway_metrics(self, self.steady_mask(steady_from)),
            "com_rms_error_m": float(np.sqrt(np.mean(np.sum(err**2, axis=1)))),
            **self._feet_metrics(walking, dt),
            **footstep_metrics(self.landings),
            "heading_error_final_deg": heading_error(self.qpos[-1], planned_heading),
            **self._saturation(),
            "iamr_mode": self.iamr_mode,
            "steps": self.meta.get("steps"),
            "stabilizer": self.meta.get("stabilizer"),
            "profile": self.meta.get("profile", "ideal"),
            **stabilized,
            "reach_limited_s": self._reach_limited(walking, dt),
            "parameters": self.meta.get("parameters"),
        }

    def _saturation(self) -> dict[str, Any]:
        """The actuator longest at its force limit, and its share of the walk."""
        share = np.asarray(self.torque_saturation)
        if share.size == 0:
            return {"torque_saturated_ratio": 0.0, "torque_saturated_joint": None}
        worst = int(np.argmax(share))
        names = self.meta.get("actuators") or []
        return {"torque_saturated_ratio": float(share[worst]),
                "torque_saturated_joint": names[worst] if worst < len(names) else None}  # fmt: skip

    def _time_walked(self) -> float:
        """The walk's duration, or the time of the fall [s]."""
        t_walk_end = float(self.meta.get("t_walk_end", self.t[-1]))
        return float(self.fall_time) if self.fell and self.fall_time is not None else t_walk_end

    def _walk_metrics(self, walked: float) -> dict[str, Any]:
        """``fell``, ``fall_time_s``, ``time_walked_s``, distances, speeds, ``froude``."""
        distance = float(self.com[-1, 0] - self.com[0, 0])
        steady = self.steady_speed()
        leg, g = self.meta.get("leg_length"), float(self.meta.get("gravity", 9.81))
        return {
            "fell": bool(self.fell),
            "fall_time_s": None if self.fall_time is None else float(self.fall_time),
            "time_walked_s": walked,
            "distance_m": distance,
            "planned_distance_m": float(self.com_ref[-1, 0] - self.com_ref[0, 0]),
            "mean_speed_mps": distance / walked if walked > 0 else 0.0,
            "steady_speed_mps": steady,
            "froude": None if steady is None or leg is None else steady**2 / (g * float(leg)),
        }

    def _support_metrics(self) -> dict[str, Any]:
        """The single-support ZMP's share inside, margin, share on the edge; swing contact."""
        single = self.support != SUPPORT_DOUBLE
        margin = self.zmp_margin[single]
        finite = margin[np.isfinite(margin)]
        # A ZMP that is undefined (no contact) counts as outside.
        inside = np.nan_to_num(margin, nan=-np.inf) >= -ZMP_EDGE_TOL_M
        on_edge = np.abs(np.nan_to_num(margin, nan=np.inf)) <= ZMP_EDGE_BAND_M
        swing_force = np.where(self.support == SUPPORT_LEFT, self.grf_right, self.grf_left)
        swing_contact = swing_force[single] > 0.0
        return {
            "zmp_inside_support_ratio": float(np.mean(inside)) if margin.size else 0.0,
            "zmp_min_margin_m": float(np.min(finite)) if finite.size else None,
            "zmp_on_edge_ratio": float(np.mean(on_edge)) if margin.size else 0.0,
            "swing_contact_ratio": float(np.mean(swing_contact)) if margin.size else 0.0,
        }

    def _torso_metrics(self, steady_from: int) -> dict[str, float]:
        """The torso's peak-to-peak roll and pitch over the steady walk, its largest angles."""
        steady = self.steady_mask(steady_from)
        roll = np.degrees(self.torso_roll)
        pitch = np.degrees(self.torso_pitch)
        return {
            "torso_roll_pp_deg": float(np.ptp(roll[steady])),
            "torso_pitch_pp_deg": float(np.ptp(pitch[steady])),
            "torso_roll_max_deg": float(np.max(np.abs(roll))),
            "torso_pitch_max_deg": float(np.max(np.abs(pitch))),
            "torso_yaw_max_deg": float(np.max(np.abs(np.degrees(np.unwrap(self.torso_yaw))))),
        }

    def _feet_metrics(self, walking: NDArray[np.bool_], dt: float) -> dict[str, Any]:
        """The largest slip and sole tilt, the time airborne and the peak normal force."""
        slip = np.concatenate([self.slip_left, self.slip_right])
        tilt = self.foot_tilt[walking] if walking.any() else self.foot_tilt
        normal = (self.grf_left + self.grf_right)[walking]
        normal = normal[int(np.argmax(normal > 0.0)) :]  # no contact is read before the first step
        mass = self.meta.get("mass")
        weight = None if mass is None else float(mass) * float(self.meta.get("gravity", 9.81))
        return {
            "slip_max_m": float(np.nanmax(slip)) if np.isfinite(slip).any() else 0.0,
            "foot_tilt_max_deg": float(np.degrees(np.max(tilt))) if tilt.size else 0.0,
            "airborne_s": float(np.count_nonzero(normal <= 0.0)) * dt,
            "normal_force_peak_ratio": (
                float(np.max(normal)) / weight if normal.size and weight else None
            ),
        }

    def _reach_limited(self, walking: NDArray[np.bool_], dt: float) -> float | None:
        scale = self.control.get("reach_scale")
        if scale is None:
            return None
        return float(np.count_nonzero(scale[walking, 0] < 1.0)) * dt


_SCALARS = ("fell", "fall_time", "meta", "control")
_CONTROL = "control_"


def _json_default(obj: object) -> object:
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    raise TypeError(f"{type(obj).__name__} is not JSON serializable")
