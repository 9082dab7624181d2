"""The raw records of a closed-loop run turned into a :class:`SimulationResult`.

:func:`ezr.sim.simulate.simulate` records, per control step, the contacts' force sums,
the torso's orientation, the soles' and foot boxes' poses and the CoM; this module
derives the measurements from them (frames and conventions: that function's docstring).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ezr.pattern import SUPPORT_DOUBLE, SUPPORT_LEFT, SUPPORT_RIGHT
from ezr.sim.footprints import landings
from ezr.sim.geometry import (
    _foot_corners,
    _roll_pitch_yaw,
    _to_frame,
    signed_distance_to_polygon,
    support_polygons,
)
from ezr.sim.result import SimulationResult

if TYPE_CHECKING:
    from ezr.sim.loop import _ClosedLoop

__all__ = ["measurements"]

_FloatArray = NDArray[np.float64]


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


def _cop(f: _FloatArray, x: _FloatArray, y: _FloatArray) -> Any:
    """(M, 2) centers of pressure from normal force sums and force-weighted x, y sums."""
    with np.errstate(invalid="ignore", divide="ignore"):
        ok = f > 1e-9
        return np.where(ok[:, None], np.column_stack([x, y]) / np.where(ok, f, 1.0)[:, None],
                        np.nan)  # fmt: skip


def _support_polygon_measures(
    loop: _ClosedLoop, raw: dict[str, _FloatArray], sl: slice, zmp: _FloatArray,
    frame_pos: _FloatArray, frame_mat: _FloatArray,
) -> tuple[_FloatArray, _FloatArray, _FloatArray]:  # fmt: skip
    """The measured support polygons, the ZMP's margin in them and their bounds.

    Returns:
        (M, 8, 2) polygons, world [m]; (M,) the ZMP's signed distance to them [m];
        (M, 4) their x min, x max, y min, y max in the frame foot's axes [m].
    """
    m = loop.model
    left_half = m.geom_size[loop.foot_geoms[0]]
    right_half = m.geom_size[loop.foot_geoms[1]]
    gpos = raw["geom_pos"][sl]
    gmat = raw["geom_mat"][sl]
    rolls = loop.pitch_ref is not None  # the soles stand on their edges in places
    left_rect = _foot_corners(gpos[:, 0], gmat[:, 0], left_half, rolls)
    right_rect = _foot_corners(gpos[:, 1], gmat[:, 1], right_half, rolls)
    polygon = support_polygons(loop.support[sl], left_rect, right_rect)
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
    return polygon, margin, bounds


def _feet_measures(
    support: NDArray[np.int64],
    sole_pos: _FloatArray,
    sole_mat: _FloatArray,
    rolled: tuple[_FloatArray, _FloatArray, _FloatArray] | None = None,
) -> tuple[_FloatArray, _FloatArray, _FloatArray]:
    """The planned support feet's slips (left, right) and largest tilt, (M,) each [m, rad].

    On a walk that rolls its soles, ``rolled`` is their planned centers (M, 2, 3), pitches
    (M, 2) and headings (M, 2) (left, right): a slip is then the sole's departure from its
    planned motion, a tilt its angle from its planned orientation.
    """
    # A foot is a planned support foot while the pattern has it on the ground.
    left_ground = support != SUPPORT_RIGHT
    right_ground = support != SUPPORT_LEFT
    if rolled is None:
        slip_left = _slip(sole_pos[:, 0], left_ground)
        slip_right = _slip(sole_pos[:, 1], right_ground)
        # Tilt of a sole: the angle between its z axis (row-major entry 8) and the vertical.
        tilt = np.arccos(np.clip(sole_mat[:, :, 8], -1.0, 1.0))  # (M, 2): left, right
    else:
        planned, pitch, yaw = rolled
        slip_left = _slip(sole_pos[:, 0] - planned[:, 0], left_ground)
        slip_right = _slip(sole_pos[:, 1] - planned[:, 1], right_ground)
        axis = np.stack([np.sin(pitch) * np.cos(yaw), np.sin(pitch) * np.sin(yaw),
                         np.cos(pitch)], axis=-1)  # fmt: skip
        measured = sole_mat[:, :, [2, 5, 8]]  # the soles' z axes
        tilt = np.arccos(np.clip(np.sum(measured * axis, axis=-1), -1.0, 1.0))
    foot_tilt = np.maximum(np.where(left_ground, tilt[:, 0], 0.0),
                           np.where(right_ground, tilt[:, 1], 0.0))  # fmt: skip
    return slip_left, slip_right, foot_tilt


def _planned_support(
    loop: _ClosedLoop, sl: slice, frame_ref: _FloatArray, is_left: NDArray[np.bool_],
    com_ref: _FloatArray, zmp_ref: _FloatArray,
) -> tuple[_FloatArray, _FloatArray]:  # fmt: skip
    """The reference CoM and ZMP in the planned frame foot's frame (level, turned) [m]."""
    com_ref_support = com_ref - frame_ref
    zmp_ref_support = zmp_ref - frame_ref[:, :2]
    if loop.yaw_ref is not None:  # turned by the planned frame foot's heading
        psi = np.where(is_left, loop.yaw_ref[sl, 1], loop.yaw_ref[sl, 2])
        cos, sin = np.cos(psi), np.sin(psi)
        for arr in (com_ref_support, zmp_ref_support):
            x, y = arr[:, 0].copy(), arr[:, 1].copy()
            arr[:, 0], arr[:, 1] = cos * x + sin * y, -sin * x + cos * y
    return com_ref_support, zmp_ref_support


#: An actuator is saturated at this share of its force limit or more.
SATURATED_SHARE = 0.99


def _saturation(loop: _ClosedLoop, force: _FloatArray, walking: NDArray[np.bool_]) -> _FloatArray:
    """(nu,) each actuator's share of the walk (to the end or the fall) at its force limit."""
    m = loop.model
    limit = np.where(m.actuator_forcelimited.astype(bool),
                     np.max(np.abs(m.actuator_forcerange), axis=1), np.inf)  # fmt: skip
    joints = m.actuator_trnid[:, 0]
    joint_limit = np.where(m.jnt_actfrclimited[joints].astype(bool),
                           np.max(np.abs(m.jnt_actfrcrange[joints]), axis=1), np.inf)  # fmt: skip
    limit = np.minimum(limit, joint_limit)
    if not walking.any():
        return np.zeros(m.nu)
    at_limit = np.abs(force[walking]) >= SATURATED_SHARE * limit
    result: _FloatArray = at_limit.mean(axis=0)
    return result


def _walk_records(
    loop: _ClosedLoop, raw: dict[str, _FloatArray], sl: slice, walked: float,
    meta: dict[str, Any],
) -> tuple[_FloatArray, dict[str, Any]]:  # fmt: skip
    """The touch-downs against the plan, and the meta with the actuators and final heading."""
    yaw_ref = None if loop.yaw_ref is None else loop.yaw_ref[sl]
    offset = raw.get("foot_offset")
    touchdowns = landings(
        loop.t[sl], loop.support[sl], raw["sole_pos"][sl], raw["sole_mat"][sl],
        (loop.foot_left_ref[sl], loop.foot_right_ref[sl]), yaw_ref,
        None if offset is None else offset[sl], walked,
    )  # fmt: skip
    meta = {
        **meta,
        "actuators": [str(loop.model.actuator(a).name) for a in range(loop.model.nu)],
        "planned_heading_final_rad": 0.0 if yaw_ref is None else float(yaw_ref[-1, 0]),
    }
    return touchdowns, meta


def measurements(
    loop: _ClosedLoop,
    n: int,
    raw: dict[str, NDArray[np.float64]],
    fell: bool,
    fall_time: float | None,
    meta: dict[str, Any],
) -> SimulationResult:
    """Turn the first ``n`` raw per-step records into a :class:`SimulationResult`."""
    sl = slice(0, n)
    t = loop.t[sl]
    support = loop.support[sl]
    frame = _frame_foot(loop.support)[sl]
    c = raw["cop"][sl]
    zmp_left = _cop(c[:, 0], c[:, 1], c[:, 2])
    zmp_right = _cop(c[:, 3], c[:, 4], c[:, 5])
    zmp = _cop(c[:, 6], c[:, 7], c[:, 8])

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
    zmp3 = np.column_stack([zmp, np.zeros(n)])
    zmp_support = _to_frame(zmp3, frame_pos, frame_mat)[:, :2]
    com_ref_support, zmp_ref_support = _planned_support(loop, sl, frame_ref, is_left[:, 0],
                                                        com_ref, zmp_ref)  # fmt: skip
    polygon, margin, bounds = _support_polygon_measures(loop, raw, sl, zmp, frame_pos, frame_mat)
    rolled = None
    if loop.pitch_ref is not None:
        planned = np.stack([loop.foot_left_ref[sl], loop.foot_right_ref[sl]], axis=1)
        sole_yaw = np.zeros((n, 2)) if loop.yaw_ref is None else loop.yaw_ref[sl, 1:3]
        rolled = (planned, loop.pitch_ref[sl], sole_yaw)
    slip_left, slip_right, foot_tilt = _feet_measures(support, sole_pos, sole_mat, rolled)
    walked = float(fall_time) if fell and fall_time is not None else loop.t_walk_end
    touchdowns, meta = _walk_records(loop, raw, sl, walked, meta)
    saturation = _saturation(loop, raw["actuator_force"][sl], t <= walked)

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
        heading_ref=np.zeros(n) if loop.yaw_ref is None else loop.yaw_ref[sl, 0].copy(),
        landings=touchdowns,
        torque_saturation=saturation,
        qpos=raw["qpos"][sl].copy(),
        fell=fell,
        fall_time=fall_time,
        meta=meta,
    )
