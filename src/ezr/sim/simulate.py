"""The MuJoCo closed loop of a walking pattern and what it measures (the paper's Section III).

The robot starts at the ``stand`` keyframe placed where the pattern's first sample puts
it, on the flat floor of ``scene.xml``, free-floating, with the model's own friction and
no help of any kind (no weld, no fixed base, no external force). Every control period
(1 ms) the position servos receive the pattern's joint angles at the current time; the
walk is followed by :data:`TAIL_S` of standing. No feedback stabilizer is applied unless
one is passed explicitly (the paper uses none).

Frames and conventions:

* world: z up, the floor is the plane z = 0, the walk goes along +x;
* support-foot frame: the sole site (sole center) of the *frame foot* of a sample,
  axes of that site. The frame foot is the supporting foot in single support; in double
  support it is the foot of the next single support (the previous one in the final
  double support), so a curve changes frame at the start of each single support;
* torso roll, pitch and yaw: the Z-Y-X Euler angles of the ``torso`` site [rad]:
  positive roll leans the torso to the right (-y), positive pitch forward (+x);
* foot slip: a foot is a planned support foot while the pattern has it on the floor
  (its single support and the double supports around it); its slip is the horizontal
  distance of its sole site from where it was at the start of that interval
  (touch-down), which also counts a foot that lifts off or rotates when it should not;
* ZMP: the center of pressure of the contact normal forces on the floor plane,
  ``Σ f_n p / Σ f_n`` over contact points ``p`` [m]; NaN when nothing touches.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ezr.errors import EzrError, SimulationError
from ezr.io import load_npz, save_npz
from ezr.pattern import SUPPORT_DOUBLE, SUPPORT_LEFT, SUPPORT_RIGHT, Pattern

if TYPE_CHECKING:
    import mujoco

__all__ = [
    "CONTROL_DT_S",
    "FALL_COM_HEIGHT_RATIO",
    "FALL_TILT_RAD",
    "METRIC_KEYS",
    "TAIL_S",
    "ZMP_EDGE_BAND_M",
    "ZMP_EDGE_TOL_M",
    "SimulationResult",
    "Stabilizer",
    "signed_distance_to_polygon",
    "simulate",
    "support_polygons",
    "view",
]

#: Control period: the servo targets are updated this often [s].
CONTROL_DT_S = 0.001
#: Standing time simulated after the end of the pattern [s].
TAIL_S = 0.5
#: Fall: the torso's z axis tilts more than this from the vertical [rad] (30°).
FALL_TILT_RAD = math.radians(30.0)
#: Fall: the CoM height drops below this share of the reference CoM height.
FALL_COM_HEIGHT_RATIO = 0.6
#: Numerical tolerance of "the ZMP lies in the support polygon" [m].
ZMP_EDGE_TOL_M = 1e-6
#: A ZMP this close to the polygon's edge means the foot is tipping about it [m].
ZMP_EDGE_BAND_M = 1e-3
#: Most vertices a support polygon can have (the hull of two rectangles).
_MAX_VERTICES = 8

#: Keys of :meth:`SimulationResult.metrics`, in this order.
METRIC_KEYS: tuple[str, ...] = (
    "fell",
    "fall_time_s",
    "time_walked_s",
    "distance_m",
    "mean_speed_mps",
    "zmp_inside_support_ratio",
    "zmp_min_margin_m",
    "zmp_on_edge_ratio",
    "swing_contact_ratio",
    "torso_roll_pp_deg",
    "torso_pitch_pp_deg",
    "torso_roll_max_deg",
    "torso_pitch_max_deg",
    "torso_yaw_max_deg",
    "com_rms_error_m",
    "slip_max_m",
    "foot_tilt_max_deg",
    "iamr_mode",
    "steps",
    "stabilizer",
    "parameters",
)

ProgressCallback = Callable[[float, float], None]


class Stabilizer(Protocol):
    """A feedback term added to the servo targets (none is part of the paper).

    Attributes:
        name: a short name, written into every output of a run that uses it.
    """

    name: str

    def __call__(
        self, model: mujoco.MjModel, data: mujoco.MjData, t: float, ctrl: NDArray[np.float64]
    ) -> None:
        """Modify ``ctrl`` (the (nu,) servo targets [rad]) in place at time ``t`` [s]."""


# --------------------------------------------------------------------------------------
# The result
# --------------------------------------------------------------------------------------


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
        qpos: (M, nq) the model's generalized positions (pelvis position, quaternion,
            joint angles in model order) [m, -, rad].
        fell: whether the fall detector stopped the run.
        fall_time: time of the fall [s], None if none.
        meta: ``iamr_mode``, ``steps``, ``parameters`` (the pattern's config),
            ``stabilizer``, ``phases``, ``mass``, ``gravity``, ``t_walk_end``,
            ``timestep``, ``control_dt``, ``fall_reason``, ``video_path``,
            ``wall_time_s``.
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
    qpos: NDArray[np.float64]
    fell: bool
    fall_time: float | None
    meta: dict[str, Any] = field(default_factory=dict)

    def __len__(self) -> int:
        return int(self.t.shape[0])

    @property
    def iamr_mode(self) -> str:
        """The pattern's IAMR mode."""
        return str(self.meta.get("iamr_mode", "unknown"))

    def arrays(self) -> dict[str, NDArray[Any]]:
        """Every array by its name in ``sim.npz``."""
        return {
            f.name: getattr(self, f.name)
            for f in dataclasses.fields(self)
            if isinstance(getattr(self, f.name), np.ndarray)
        }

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
        fell = bool(meta.pop("fell"))
        fall_time = meta.pop("fall_time")
        return cls(
            **{n: arrays[n] for n in names},
            fell=fell,
            fall_time=None if fall_time is None else float(fall_time),
            meta=meta,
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
            ``mean_speed_mps``, ``zmp_inside_support_ratio`` (share of single-support
            samples whose measured ZMP lies in the support polygon),
            ``zmp_min_margin_m`` (smallest signed distance over single-support samples,
            negative outside), ``zmp_on_edge_ratio`` (share of single-support samples
            whose ZMP is within :data:`ZMP_EDGE_BAND_M` of the edge: the foot rotates
            about it), ``swing_contact_ratio`` (share of single-support samples in
            which the planned swing foot still touches the floor (any normal force):
            lift-off late or touch-down early; the measured ZMP then lies between the
            feet, outside the planned polygon), ``torso_roll_pp_deg``, ``torso_pitch_pp_deg``
            (peak-to-peak over the steady walk), ``torso_roll_max_deg``,
            ``torso_pitch_max_deg`` (max |angle| over the run), ``torso_yaw_max_deg``
            (largest heading change, unwrapped), ``com_rms_error_m``
            (horizontal RMS of response minus reference), ``slip_max_m``,
            ``foot_tilt_max_deg`` (largest tilt of a planned support foot's sole from the
            horizontal over the walk, before a fall: the foot rolling over an edge),
            ``iamr_mode``,
            ``steps``, ``stabilizer`` and ``parameters``.
        """
        single = self.support != SUPPORT_DOUBLE
        margin = self.zmp_margin[single]
        finite = margin[np.isfinite(margin)]
        # A ZMP that is undefined (no contact) counts as outside.
        inside = np.nan_to_num(margin, nan=-np.inf) >= -ZMP_EDGE_TOL_M
        on_edge = np.abs(np.nan_to_num(margin, nan=np.inf)) <= ZMP_EDGE_BAND_M
        steady = self.steady_mask(steady_from)
        swing_force = np.where(self.support == SUPPORT_LEFT, self.grf_right, self.grf_left)
        swing_contact = swing_force[single] > 0.0
        roll = np.degrees(self.torso_roll)
        pitch = np.degrees(self.torso_pitch)
        t_walk_end = float(self.meta.get("t_walk_end", self.t[-1]))
        walked = float(self.fall_time) if self.fell and self.fall_time is not None else t_walk_end
        distance = float(self.com[-1, 0] - self.com[0, 0])
        err = self.com[:, :2] - self.com_ref[:, :2]
        slip = np.concatenate([self.slip_left, self.slip_right])
        walking = self.t <= walked
        tilt = self.foot_tilt[walking] if walking.any() else self.foot_tilt
        return {
            "fell": bool(self.fell),
            "fall_time_s": None if self.fall_time is None else float(self.fall_time),
            "time_walked_s": walked,
            "distance_m": distance,
            "mean_speed_mps": distance / walked if walked > 0 else 0.0,
            "zmp_inside_support_ratio": float(np.mean(inside)) if margin.size else 0.0,
            "zmp_min_margin_m": float(np.min(finite)) if finite.size else None,
            "zmp_on_edge_ratio": float(np.mean(on_edge)) if margin.size else 0.0,
            "swing_contact_ratio": float(np.mean(swing_contact)) if margin.size else 0.0,
            "torso_roll_pp_deg": float(np.ptp(roll[steady])),
            "torso_pitch_pp_deg": float(np.ptp(pitch[steady])),
            "torso_roll_max_deg": float(np.max(np.abs(roll))),
            "torso_pitch_max_deg": float(np.max(np.abs(pitch))),
            "torso_yaw_max_deg": float(np.max(np.abs(np.degrees(np.unwrap(self.torso_yaw))))),
            "com_rms_error_m": float(np.sqrt(np.mean(np.sum(err**2, axis=1)))),
            "slip_max_m": float(np.nanmax(slip)) if np.isfinite(slip).any() else 0.0,
            "foot_tilt_max_deg": float(np.degrees(np.max(tilt))) if tilt.size else 0.0,
            "iamr_mode": self.iamr_mode,
            "steps": self.meta.get("steps"),
            "stabilizer": self.meta.get("stabilizer"),
            "parameters": self.meta.get("parameters"),
        }


_SCALARS = ("fell", "fall_time", "meta")


def _json_default(obj: object) -> object:
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    raise TypeError(f"{type(obj).__name__} is not JSON serializable")


# --------------------------------------------------------------------------------------
# Geometry
# --------------------------------------------------------------------------------------


def _convex_hull(points: NDArray[np.float64]) -> NDArray[np.float64]:
    """Counter-clockwise convex hull of 2-D points (scipy's Qhull), collinear points dropped."""
    return np.asarray(points[_hull_vertices(points)], dtype=float)


def signed_distance_to_polygon(point: ArrayLike, polygon: ArrayLike) -> NDArray[np.float64]:
    """Signed distance of points to convex polygons, positive inside [m].

    Args:
        point: (..., 2) points.
        polygon: (..., K, 2) convex polygons, counter-clockwise; rows may be padded with
            NaN (or repeat a vertex) after the last vertex.

    Returns:
        (...,) distance to the nearest edge, positive inside, negative outside; NaN
        where the point is NaN or the polygon has fewer than 3 vertices.
    """
    p = np.asarray(point, dtype=float)
    poly = np.asarray(polygon, dtype=float)
    if p.shape[-1] != 2 or poly.shape[-1] != 2 or poly.shape[:-2] != p.shape[:-1]:
        raise EzrError(f"point {p.shape} and polygon {poly.shape}: expected (..., 2), (..., K, 2)")
    valid = np.isfinite(poly).all(axis=-1)
    count = valid.sum(axis=-1)
    # Pad with the last valid vertex so padded edges have zero length.
    last = np.take_along_axis(poly, np.maximum(count - 1, 0)[..., None, None], axis=-2)
    poly = np.where(valid[..., None], poly, last)
    nxt = np.roll(poly, -1, axis=-2)
    # The closing edge goes from the last valid vertex to the first one.
    edge = nxt - poly
    length = np.linalg.norm(edge, axis=-1)
    rel = p[..., None, :] - poly
    cross = edge[..., 0] * rel[..., 1] - edge[..., 1] * rel[..., 0]
    degenerate = length < 1e-12
    with np.errstate(invalid="ignore", divide="ignore"):
        line = np.where(degenerate, np.inf, cross / np.where(degenerate, 1.0, length))
        s = np.clip(np.sum(rel * edge, axis=-1) / np.where(degenerate, 1.0, length**2), 0.0, 1.0)
    closest = poly + s[..., None] * edge
    seg = np.linalg.norm(p[..., None, :] - closest, axis=-1)
    inside = np.all(np.where(degenerate, True, cross >= 0.0), axis=-1)
    dist = np.where(inside, np.min(line, axis=-1), -np.min(seg, axis=-1))
    bad = (count < 3) | ~np.isfinite(p).all(axis=-1)
    return np.where(bad, np.nan, dist)


def _roll_pitch_yaw(
    xmat: NDArray[np.float64],
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Roll, pitch and yaw (Z-Y-X Euler) of (M, 9) row-major rotation matrices [rad].

    ``R = Rz(yaw) Ry(pitch) Rx(roll)``: positive roll leans the torso towards -y
    (right), positive pitch towards +x (forward).
    """
    r10, r00 = xmat[:, 3], xmat[:, 0]
    r20, r21, r22 = xmat[:, 6], xmat[:, 7], xmat[:, 8]
    return np.arctan2(r21, r22), np.arctan2(-r20, np.hypot(r21, r22)), np.arctan2(r10, r00)


def _to_frame(
    p: NDArray[np.float64], origin: NDArray[np.float64], xmat: NDArray[np.float64]
) -> NDArray[np.float64]:
    """(M, 3) points ``p`` in frames with (M, 3) origins and (M, 9) row-major axes."""
    rot = xmat.reshape(-1, 3, 3)
    return np.einsum("mji,mj->mi", rot, p - origin)


# --------------------------------------------------------------------------------------
# The closed loop
# --------------------------------------------------------------------------------------


class _ClosedLoop:
    """The model, its data and the pattern's servo targets at the control period."""

    def __init__(
        self,
        pattern: Pattern,
        model: mujoco.MjModel | None,
        stabilizer: Stabilizer | None,
    ) -> None:
        import mujoco

        from ezr.robots.model import load_model

        if pattern.q is None or pattern.joint_names is None or pattern.base_pos is None:
            raise SimulationError(
                "the pattern has no joint angles (q): run `ezr plan` (or "
                "ezr.pipeline.plan_pattern) to add them by inverse kinematics first"
            )
        if pattern.base_quat is None:
            raise SimulationError("the pattern has joint angles but no pelvis orientation")
        pattern.validate()  # finite joint targets, shapes, monotonic time: or PatternError
        from ezr.pipeline import robot_name

        if model is None:
            model = load_model(scene=True, robot=robot_name(pattern))
        self.model = model
        m = self.model
        timestep = float(m.opt.timestep)
        if timestep > CONTROL_DT_S + 1e-12:
            raise SimulationError(
                f"model timestep={timestep} s is too long: the physics step must be "
                f"<= {CONTROL_DT_S} s"
            )
        self.substeps = round(CONTROL_DT_S / timestep)
        if abs(self.substeps * timestep - CONTROL_DT_S) > 1e-9:
            raise SimulationError(
                f"model timestep={timestep} s does not divide the control period {CONTROL_DT_S} s"
            )
        self.stabilizer = stabilizer
        self.pattern = pattern

        names = [str(n) for n in pattern.joint_names]
        try:
            self.qpos_adr = np.array([m.jnt_qposadr[m.joint(n).id] for n in names])
        except KeyError as exc:
            raise SimulationError(f"pattern joint {exc} is not a joint of the model") from None
        column = {n: i for i, n in enumerate(names)}
        act_cols = []
        for a in range(m.nu):
            joint = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, int(m.actuator_trnid[a, 0]))
            if joint not in column:
                raise SimulationError(
                    f"actuator {a} drives joint {joint!r}, absent from the pattern"
                )
            act_cols.append(column[joint])
        self.act_cols = np.asarray(act_cols)

        # Servo targets at the control times: the walk, then TAIL_S of standing.
        t_pat = np.asarray(pattern.t, dtype=float)
        self.t_walk_end = float(t_pat[-1])
        n_ctrl = round((self.t_walk_end - t_pat[0] + TAIL_S) / CONTROL_DT_S) + 1
        self.t = t_pat[0] + CONTROL_DT_S * np.arange(n_ctrl)
        tc = np.minimum(self.t, self.t_walk_end)
        q = np.asarray(pattern.q, dtype=float)
        self.q_ctrl = np.column_stack([np.interp(tc, t_pat, q[:, j]) for j in range(q.shape[1])])
        self.com_ref = np.column_stack(
            [np.interp(tc, t_pat, pattern.com_pos[:, j]) for j in range(3)]
        )
        self.zmp_ref = np.column_stack(
            [np.interp(tc, t_pat, pattern.zmp_ref[:, j]) for j in range(2)]
        )
        self.foot_left_ref = np.column_stack(
            [np.interp(tc, t_pat, pattern.foot_left[:, j]) for j in range(3)]
        )
        self.foot_right_ref = np.column_stack(
            [np.interp(tc, t_pat, pattern.foot_right[:, j]) for j in range(3)]
        )
        idx = np.clip(np.searchsorted(t_pat, self.t - 1e-9), 0, len(t_pat) - 1)
        support = np.asarray(pattern.support, dtype=np.int64)[idx]
        support[self.t > self.t_walk_end + 1e-9] = SUPPORT_DOUBLE
        self.support = support

        self.data = mujoco.MjData(m)
        key = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, "stand")
        if key < 0:
            raise SimulationError("the model has no 'stand' keyframe")
        mujoco.mj_resetDataKeyframe(m, self.data, key)
        self.data.qpos[0:3] = pattern.base_pos[0]
        self.data.qpos[3:7] = pattern.base_quat[0]
        self.data.qpos[self.qpos_adr] = q[0]
        self.data.qvel[:] = 0.0
        self.data.time = float(self.t[0])
        self.data.ctrl[:] = self.q_ctrl[0, self.act_cols]
        mujoco.mj_forward(m, self.data)

        try:
            self.floor = m.geom("floor").id
            self.foot_geoms = (
                m.geom("left_foot_collision").id,
                m.geom("right_foot_collision").id,
            )
            self.sole_sites = (m.site("left_sole").id, m.site("right_sole").id)
            self.torso_site = m.site("torso").id
            self.pelvis = m.body("pelvis").id
        except KeyError as exc:
            raise SimulationError(
                f"the model lacks {exc}: expected the MARI-3 scene (ezr.robots.model.load_model())"
            ) from None
        self.cos_tilt = math.cos(FALL_TILT_RAD)
        self._force = np.zeros(6)
        self.k = 0

    def __len__(self) -> int:
        return int(self.t.shape[0])

    def step(self) -> None:
        """Apply the servo targets of control step ``k`` and step the physics.

        Only the first physics substep is taken: afterwards the data's derived
        quantities (kinematics, contacts, contact forces) are still those of the state
        at time ``t[k]``, which :func:`simulate` records before :meth:`finish_step`
        takes the remaining substeps.
        """
        import mujoco

        ctrl = self.q_ctrl[self.k, self.act_cols]
        if self.stabilizer is not None:
            ctrl = ctrl.copy()
            self.stabilizer(self.model, self.data, float(self.t[self.k]), ctrl)
        self.data.ctrl[:] = ctrl
        mujoco.mj_step(self.model, self.data)

    def finish_step(self) -> None:
        """The remaining substeps of the control period."""
        import mujoco

        for _ in range(self.substeps - 1):
            mujoco.mj_step(self.model, self.data)
        self.k += 1

    def contact_cop(self) -> tuple[float, float, float, float, float, float, float, float, float]:
        """Normal force and force-weighted x, y sums: left, right, whole robot [N, N·m]."""
        import mujoco

        d = self.data
        left, right = self.foot_geoms
        fl = xl = yl = fr = xr = yr = fa = xa = ya = 0.0
        force = self._force
        for i in range(d.ncon):
            con = d.contact[i]
            g1, g2 = int(con.geom1), int(con.geom2)
            if self.floor not in (g1, g2):
                continue
            mujoco.mj_contactForce(self.model, d, i, force)
            fn = float(force[0])
            px, py = float(con.pos[0]), float(con.pos[1])
            fa += fn
            xa += fn * px
            ya += fn * py
            other = g2 if g1 == self.floor else g1
            if other == left:
                fl += fn
                xl += fn * px
                yl += fn * py
            elif other == right:
                fr += fn
                xr += fn * px
                yr += fn * py
        return fl, xl, yl, fr, xr, yr, fa, xa, ya


def _frame_foot(support: NDArray[np.int64]) -> NDArray[np.int64]:
    """Frame foot per sample: the support foot, else the next (or last) support foot."""
    out = np.array(support, dtype=np.int64)
    single = np.flatnonzero(out != SUPPORT_DOUBLE)
    if single.size == 0:
        return np.full_like(out, SUPPORT_RIGHT)
    nxt = np.searchsorted(single, np.arange(out.size))
    nxt = np.minimum(nxt, single.size - 1)
    return np.asarray(out[single[nxt]], dtype=np.int64)


def _slip(sole: NDArray[np.float64], on_ground: NDArray[np.bool_]) -> NDArray[np.float64]:
    """Horizontal displacement from the touch-down position over each on-ground interval."""
    slip = np.full(sole.shape[0], np.nan)
    edges = np.flatnonzero(np.diff(on_ground.astype(np.int8)) != 0) + 1
    starts = np.r_[0, edges]
    ends = np.r_[edges, on_ground.size]
    for s, e in zip(starts, ends, strict=True):
        if on_ground[s]:
            slip[s:e] = np.linalg.norm(sole[s:e, :2] - sole[s, :2], axis=1)
    return slip


def _foot_corners(
    geom_xpos: NDArray[np.float64], geom_xmat: NDArray[np.float64], half: NDArray[np.float64]
) -> NDArray[np.float64]:
    """(M, 4, 2) floor projection of a box's bottom face, counter-clockwise seen from above."""
    signs = np.array([[1.0, 1.0], [-1.0, 1.0], [-1.0, -1.0], [1.0, -1.0]])
    local = np.column_stack([signs * half[:2], np.full(4, -half[2])])  # (4, 3)
    rot = geom_xmat.reshape(-1, 3, 3)
    world = geom_xpos[:, None, :] + np.einsum("mij,kj->mki", rot, local)
    return world[..., :2]


def support_polygons(
    support: NDArray[np.int64], left: NDArray[np.float64], right: NDArray[np.float64]
) -> NDArray[np.float64]:
    """(M, 8, 2) NaN-padded support polygons from the (M, 4, 2) foot rectangles.

    The support foot's rectangle in single support, the convex hull of both in double
    support (``support`` codes of :mod:`ezr.pattern`); counter-clockwise.
    """
    m = support.shape[0]
    poly = np.full((m, _MAX_VERTICES, 2), np.nan)
    is_left = support == SUPPORT_LEFT
    is_right = support == SUPPORT_RIGHT
    poly[is_left, :4] = left[is_left]
    poly[is_right, :4] = right[is_right]
    double = np.flatnonzero(support == SUPPORT_DOUBLE)
    corners = np.concatenate([left, right], axis=1)  # (M, 8, 2)
    # The feet hardly move in a double support, so the hull's vertices are the same
    # corners from sample to sample: take them from the previous sample when all eight
    # corners are still inside or on that polygon, else ask Qhull again.
    vertices: NDArray[np.intp] | None = None
    for i in double:
        pts = corners[i]
        if vertices is None or not _all_inside(pts, pts[vertices]):
            vertices = _hull_vertices(pts)
        poly[i, : len(vertices)] = pts[vertices]
    return poly


def _hull_vertices(points: NDArray[np.float64]) -> NDArray[np.intp]:
    """Indices of the counter-clockwise convex hull of 2-D points (scipy's Qhull)."""
    from scipy.spatial import ConvexHull

    return np.asarray(ConvexHull(points).vertices, dtype=np.intp)


def _all_inside(points: NDArray[np.float64], polygon: NDArray[np.float64]) -> bool:
    """Whether every point lies inside or on a counter-clockwise convex polygon."""
    edge = np.roll(polygon, -1, axis=0) - polygon  # (K, 2)
    rel = points[None, :, :] - polygon[:, None, :]  # (K, P, 2)
    cross = edge[:, None, 0] * rel[..., 1] - edge[:, None, 1] * rel[..., 0]
    return bool(np.all(cross >= -1e-12))


def _measurements(
    loop: _ClosedLoop,
    n: int,
    raw: dict[str, NDArray[np.float64]],
    fell: bool,
    fall_time: float | None,
    meta: dict[str, Any],
) -> SimulationResult:
    """Turn the raw per-step records into a :class:`SimulationResult`."""
    m = loop.model
    sl = slice(0, n)
    t = loop.t[sl]
    support = loop.support[sl]
    frame = _frame_foot(loop.support)[sl]

    def cop(f: NDArray[np.float64], x: NDArray[np.float64], y: NDArray[np.float64]) -> Any:
        with np.errstate(invalid="ignore", divide="ignore"):
            ok = f > 1e-9
            return np.where(ok[:, None], np.column_stack([x, y]) / np.where(ok, f, 1.0)[:, None],
                            np.nan)  # fmt: skip

    c = raw["cop"][sl]
    zmp_left = cop(c[:, 0], c[:, 1], c[:, 2])
    zmp_right = cop(c[:, 3], c[:, 4], c[:, 5])
    zmp = cop(c[:, 6], c[:, 7], c[:, 8])

    roll, pitch, yaw = _roll_pitch_yaw(raw["torso_xmat"][sl])
    sole_pos = raw["sole_pos"][sl]  # (M, 2, 3): left, right
    sole_mat = raw["sole_mat"][sl]
    is_left = (frame == SUPPORT_LEFT)[:, None]
    frame_pos = np.where(is_left, sole_pos[:, 0], sole_pos[:, 1])
    frame_mat = np.where(is_left, sole_mat[:, 0], sole_mat[:, 1])
    frame_ref = np.where(is_left, loop.foot_left_ref[sl], loop.foot_right_ref[sl])

    com = raw["com"][sl]
    com_ref = loop.com_ref[sl]
    zmp_ref = loop.zmp_ref[sl]
    com_support = _to_frame(com, frame_pos, frame_mat)
    com_ref_support = com_ref - frame_ref  # the planned soles are level and face +x
    zmp3 = np.column_stack([zmp, np.zeros(n)])
    zmp_support = _to_frame(zmp3, frame_pos, frame_mat)[:, :2]
    zmp_ref_support = zmp_ref - frame_ref[:, :2]

    left_half = m.geom_size[loop.foot_geoms[0]]
    right_half = m.geom_size[loop.foot_geoms[1]]
    gpos = raw["geom_pos"][sl]
    gmat = raw["geom_mat"][sl]
    left_rect = _foot_corners(gpos[:, 0], gmat[:, 0], left_half)
    right_rect = _foot_corners(gpos[:, 1], gmat[:, 1], right_half)
    polygon = support_polygons(support, left_rect, right_rect)
    margin = signed_distance_to_polygon(zmp, polygon)
    poly3 = np.concatenate([polygon, np.zeros((*polygon.shape[:2], 1))], axis=-1)
    rot = frame_mat.reshape(-1, 3, 3)
    poly_local = np.einsum("mji,mkj->mki", rot, poly3 - frame_pos[:, None, :])
    with np.errstate(invalid="ignore"):
        bounds = np.column_stack(
            [
                np.nanmin(poly_local[..., 0], axis=1),
                np.nanmax(poly_local[..., 0], axis=1),
                np.nanmin(poly_local[..., 1], axis=1),
                np.nanmax(poly_local[..., 1], axis=1),
            ]
        )

    # A foot is a planned support foot while the pattern has it on the ground.
    left_ground = support != SUPPORT_RIGHT
    right_ground = support != SUPPORT_LEFT
    slip_left = _slip(sole_pos[:, 0], left_ground)
    slip_right = _slip(sole_pos[:, 1], right_ground)
    # Tilt of a sole: the angle between its z axis (row-major entry 8) and the vertical.
    tilt = np.arccos(np.clip(sole_mat[:, :, 8], -1.0, 1.0))  # (M, 2): left, right
    foot_tilt = np.maximum(np.where(left_ground, tilt[:, 0], 0.0),
                           np.where(right_ground, tilt[:, 1], 0.0))  # fmt: skip

    return SimulationResult(
        t=t.copy(),
        grf_left=c[:, 0].copy(),
        grf_right=c[:, 3].copy(),
        torso_roll=roll,
        torso_pitch=pitch,
        torso_yaw=yaw,
        com=com.copy(),
        com_ref=com_ref.copy(),
        com_support=com_support,
        com_ref_support=com_ref_support,
        support=support.copy(),
        frame_foot=frame,
        zmp=zmp,
        zmp_left=zmp_left,
        zmp_right=zmp_right,
        zmp_ref=zmp_ref.copy(),
        zmp_support=zmp_support,
        zmp_ref_support=zmp_ref_support,
        polygon=polygon,
        polygon_support_bounds=bounds,
        zmp_margin=margin,
        sole_left=sole_pos[:, 0].copy(),
        sole_right=sole_pos[:, 1].copy(),
        slip_left=slip_left,
        slip_right=slip_right,
        foot_tilt=foot_tilt,
        qpos=raw["qpos"][sl].copy(),
        fell=fell,
        fall_time=fall_time,
        meta=meta,
    )


# --------------------------------------------------------------------------------------
# Video
# --------------------------------------------------------------------------------------


class _Video:
    """Offscreen frames of a camera tracking the pelvis, streamed to MP4 (GIF fallback)."""

    def __init__(
        self, model: mujoco.MjModel, path: Path, fps: float, width: int = 640, height: int = 360
    ) -> None:
        import mujoco

        if fps <= 0:
            raise SimulationError(f"video_fps={fps} must be > 0")
        width = min(width, int(model.vis.global_.offwidth))
        height = min(height, int(model.vis.global_.offheight))
        try:
            self.renderer = mujoco.Renderer(model, height=height, width=width)
        except Exception as exc:
            raise SimulationError(
                f"cannot render offscreen ({exc}); set MUJOCO_GL=egl or osmesa"
            ) from exc
        # Shadows and the floor's reflection make a software-rendered (llvmpipe) frame
        # ~5x slower (150 ms against 25 ms at 640x360); they are visual only.
        self.renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = False
        self.renderer.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = False
        # A camera that looks at the pelvis in every frame (set explicitly rather than
        # MuJoCo's tracking mode, which keeps the offset of an initial look-at point).
        self.pelvis = model.body("pelvis").id
        self.camera = mujoco.MjvCamera()
        self.camera.type = mujoco.mjtCamera.mjCAMERA_FREE
        self.camera.distance = 2.8
        self.camera.azimuth = 135.0
        self.camera.elevation = -12.0
        self.fps = float(fps)
        self.period = 1.0 / self.fps
        self.next_t = -math.inf
        self.target = path
        self.path = path
        self.tmp = path.with_name(f".{path.stem}-partial{path.suffix}")
        self.writer: Any = None
        self.frames = 0
        self._open(path.suffix.lower() != ".gif")

    def _open(self, mp4: bool) -> None:
        import imageio.v2 as imageio

        if mp4:
            try:
                self.path = self.target.with_suffix(".mp4")
                self.tmp = self.path.with_name(f".{self.path.stem}-partial.mp4")
                self.writer = imageio.get_writer(
                    self.tmp, fps=self.fps, codec="libx264", quality=7, macro_block_size=8,
                    format="FFMPEG",
                )  # fmt: skip
                return
            except Exception as exc:
                print(f"ezr: MP4 writing failed ({exc}); writing a GIF instead", file=sys.stderr)
        self.path = self.target.with_suffix(".gif")
        self.tmp = self.path.with_name(f".{self.path.stem}-partial.gif")
        self.writer = imageio.get_writer(self.tmp, duration=1000.0 / self.fps, loop=0)

    def maybe_frame(self, data: mujoco.MjData, t: float) -> None:
        """Render a frame if one is due at time ``t`` [s]."""
        if t + 1e-9 < self.next_t:
            return
        self.next_t = (t if self.next_t == -math.inf else self.next_t) + self.period
        pelvis = data.xpos[self.pelvis]
        self.camera.lookat[:] = (pelvis[0], pelvis[1], 0.5)
        self.renderer.update_scene(data, camera=self.camera)
        frame = self.renderer.render()
        try:
            self.writer.append_data(frame)
        except Exception as exc:
            if self.frames == 0 and self.path.suffix == ".mp4":
                self._discard()
                self._open(False)
                self.writer.append_data(frame)
            else:
                raise SimulationError(f"writing video {str(self.path)!r} failed: {exc}") from exc
        self.frames += 1

    def _discard(self) -> None:
        try:
            self.writer.close()
        except Exception:
            pass
        self.tmp.unlink(missing_ok=True)

    def close(self, keep: bool) -> Path | None:
        """Finish the file; move it into place when ``keep``; return its path."""
        self.renderer.close()
        if not keep or self.frames == 0:
            self._discard()
            return None
        self.writer.close()
        os.replace(self.tmp, self.path)
        return self.path


# --------------------------------------------------------------------------------------
# Public functions
# --------------------------------------------------------------------------------------


def _meta(pattern: Pattern, loop: _ClosedLoop, stabilizer: Stabilizer | None) -> dict[str, Any]:
    config = pattern.meta.get("config", {})
    steps = pattern.meta.get("steps", config.get("gait", {}).get("steps"))
    return {
        "iamr_mode": pattern.meta.get("iamr_mode", "unknown"),
        "steps": None if steps is None else int(steps),
        "parameters": config,
        "stabilizer": None if stabilizer is None else str(stabilizer.name),
        "phases": pattern.phases,
        "mass": float(sum(loop.model.body_mass)),
        "gravity": float(-loop.model.opt.gravity[2]),
        "t_walk_end": loop.t_walk_end,
        "tail_s": TAIL_S,
        "timestep": float(loop.model.opt.timestep),
        "control_dt": CONTROL_DT_S,
    }


def simulate(
    pattern: Pattern,
    *,
    model: mujoco.MjModel | None = None,
    video_path: str | Path | None = None,
    video_fps: float = 30,
    stabilizer: Stabilizer | None = None,
    progress: ProgressCallback | None = None,
    stop_on_fall: bool = True,
) -> SimulationResult:
    """Run the pattern in closed loop on the MuJoCo model and measure the walk.

    Args:
        pattern: a pattern with joint angles (``q``) and the pelvis pose.
        model: the MuJoCo scene (``ezr.robots.model.load_model()`` when omitted); its timestep
            must divide the 1 ms control period.
        video_path: write a video of a camera tracking the pelvis here (MP4; a ``.gif``
            if MP4 writing fails or the name ends in ``.gif``). The actual path is in
            ``result.meta["video_path"]``. Rendering does not change the physics.
        video_fps: video frame rate [1/s].
        stabilizer: an optional feedback term on the servo targets; None (the paper's
            open-loop pattern tracking) by default.
        progress: called as ``progress(t_done_s, t_total_s)`` about every 0.1 s of
            simulated time.
        stop_on_fall: stop at the first detected fall (the default); when false the
            fall is recorded and the run goes on to the end (for benchmarks).

    Returns:
        The measurements. A fall (torso tilt above 30° or CoM below 60 % of the
        reference height) stops the run and sets ``fell`` and ``fall_time``.

    Raises:
        PatternError: the pattern's arrays or meta are invalid (non-finite joint
            targets, wrong shapes, time not increasing, …).
        SimulationError: the pattern has no joint angles, the model does not fit it, or
            the simulation became unstable.
    """
    import mujoco

    wall0 = time.perf_counter()
    loop = _ClosedLoop(pattern, model, stabilizer)
    video = None
    if video_path is not None:
        video = _Video(loop.model, Path(video_path), video_fps)
    n_total = len(loop)
    raw = {
        "cop": np.zeros((n_total, 9)),
        "torso_xmat": np.zeros((n_total, 9)),
        "com": np.zeros((n_total, 3)),
        "sole_pos": np.zeros((n_total, 2, 3)),
        "sole_mat": np.zeros((n_total, 2, 9)),
        "geom_pos": np.zeros((n_total, 2, 3)),
        "geom_mat": np.zeros((n_total, 2, 9)),
        "qpos": np.zeros((n_total, loop.model.nq)),
    }
    d = loop.data
    sites = list(loop.sole_sites)
    geoms = list(loop.foot_geoms)
    fell = False
    fall_time: float | None = None
    fall_reason = None
    report_every = max(1, round(0.1 / CONTROL_DT_S))
    t_total = float(loop.t[-1] - loop.t[0])
    n = 0
    ok = False
    try:
        for k in range(n_total):
            if video is not None:
                video.maybe_frame(d, float(loop.t[k]))
            qpos_before = d.qpos.copy()
            loop.step()
            # Derived quantities now describe the state at t[k] (see _ClosedLoop.step).
            if d.warning[mujoco.mjtWarning.mjWARN_BADQACC].number > 0:
                raise SimulationError(
                    f"the simulation became unstable at t={loop.t[k]:.3f} s (bad accelerations)"
                )
            raw["cop"][k] = loop.contact_cop()
            raw["qpos"][k] = qpos_before
            torso = d.site_xmat[loop.torso_site]
            raw["torso_xmat"][k] = torso
            raw["com"][k] = d.subtree_com[loop.pelvis]
            raw["sole_pos"][k] = d.site_xpos[sites]
            raw["sole_mat"][k] = d.site_xmat[sites]
            raw["geom_pos"][k] = d.geom_xpos[geoms]
            raw["geom_mat"][k] = d.geom_xmat[geoms]
            n = k + 1
            if not fell:
                if torso[8] < loop.cos_tilt:
                    fell, fall_reason = True, "torso tilt above 30 deg"
                elif raw["com"][k, 2] < FALL_COM_HEIGHT_RATIO * loop.com_ref[k, 2]:
                    fell, fall_reason = True, "CoM below 60 % of the reference height"
                if fell:
                    fall_time = float(loop.t[k])
                    if stop_on_fall:
                        break
            loop.finish_step()
            if progress is not None and (k % report_every == 0 or k == n_total - 1):
                progress(float(loop.t[k] - loop.t[0]), t_total)
        ok = True
    finally:
        video_file = video.close(keep=ok) if video is not None else None
    meta = _meta(pattern, loop, stabilizer)
    meta["fall_reason"] = fall_reason
    meta["video_path"] = None if video_file is None else str(video_file)
    result = _measurements(loop, n, raw, fell, fall_time, meta)
    result.meta["wall_time_s"] = time.perf_counter() - wall0
    return result


def _has_display() -> bool:
    if sys.platform in ("darwin", "win32"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def view(
    pattern: Pattern,
    *,
    model: mujoco.MjModel | None = None,
    stabilizer: Stabilizer | None = None,
) -> None:
    """Replay the closed loop in real time in the interactive MuJoCo viewer.

    The same physics as :func:`simulate` (nothing is measured); the replay stops at the
    end of the walk plus the standing tail, at a fall, or when the window is closed.

    Raises:
        SimulationError: no display is available, or the viewer cannot open.
    """
    if not _has_display():
        raise SimulationError(
            "no display: the viewer needs an X11 or Wayland session (DISPLAY is unset); "
            "use the video instead"
        )
    import mujoco.viewer

    loop = _ClosedLoop(pattern, model, stabilizer)
    try:
        handle = mujoco.viewer.launch_passive(loop.model, loop.data)
    except Exception as exc:
        raise SimulationError(f"no display: the viewer cannot open ({exc})") from exc
    with handle as viewer:
        viewer.cam.type = mujoco.mjtCamera.mjCAMERA_TRACKING
        viewer.cam.trackbodyid = loop.pelvis
        viewer.cam.distance = 2.4
        start = time.perf_counter()
        for k in range(len(loop)):
            if not viewer.is_running():
                break
            loop.step()
            loop.finish_step()
            if loop.data.site_xmat[loop.torso_site][8] < loop.cos_tilt:
                break
            viewer.sync()
            ahead = (loop.t[k] - loop.t[0]) - (time.perf_counter() - start)
            if ahead > 0:
                time.sleep(ahead)
