"""What a browser replay shows, as arrays: the robot's shapes, its poses, the overlays.

:func:`scene` reads a simulated walk (and its plan, for the ghost) into one JSON-ready
dict that ``replay.js`` draws: the robot's visual geoms and meshes (from the compiled
MuJoCo model, so any robot that simulates also replays), each body's pose per frame, the
support polygon, planned and measured ZMP, CoM, DCM, contact forces and footsteps per
frame, and the time series at the simulation's full rate. Arrays travel as base64 of
little-endian float32 (indices as uint16/uint32), decoded by the page.

Frames are the simulation's samples every ``1 / fps`` seconds, and every sample where the
ZMP reaches or leaves the support polygon's edge (a tip begins or ends) and the fall:
decimation never drops the instant a foot tips or the robot falls.
"""

from __future__ import annotations

import base64
import math
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ezr.errors import EzrError
from ezr.sim.result import ZMP_EDGE_BAND_M

if TYPE_CHECKING:
    import mujoco

    from ezr.pattern import Pattern
    from ezr.sim.result import SimulationResult

__all__ = [
    "DEFAULT_FPS",
    "b64",
    "frame_indices",
    "live_scene",
    "planned_qpos",
    "poses",
    "scene",
    "shape_bodies",
]

#: Frames of motion per second of walk: above the ~30 fps the eye needs for motion.
DEFAULT_FPS = 50.0

#: The robot's colour in the replay (the plan's ghost is drawn translucent blue).
ROBOT_COLOR = "#e07a2e"

_GEOM_TYPES = {2: "sphere", 3: "capsule", 4: "ellipsoid", 5: "cylinder", 6: "box", 7: "mesh"}


def b64(values: NDArray[Any], dtype: str = "<f4") -> str:
    """``values`` as base64 of little-endian ``dtype`` (the page decodes it)."""
    return base64.b64encode(np.ascontiguousarray(values, dtype=dtype).tobytes()).decode("ascii")


def frame_indices(t: NDArray[np.float64], margin: NDArray[np.float64], fps: float,
                  fall_time: float | None) -> NDArray[np.int64]:  # fmt: skip
    """The samples shown as frames: every ``1 / fps`` s, each tip's start and end, the fall.

    Args:
        t: (M,) sample times [s].
        margin: (M,) the ZMP's signed distance to the support polygon's edge [m] (NaN
            without contact); a tip is a run of samples within :data:`ZMP_EDGE_BAND_M`.
        fps: frames per second of walk, > 0.
        fall_time: the fall [s], or None.

    Raises:
        EzrError: ``fps`` is not a positive finite number.
    """
    if not (isinstance(fps, (int, float)) and math.isfinite(fps) and fps > 0):
        raise EzrError(f"fps={fps!r} must be a positive number of frames per second")
    if len(t) == 0:
        return np.zeros(0, dtype=np.int64)
    slots = np.floor((t - t[0]) * fps + 1e-9).astype(np.int64)
    regular = np.flatnonzero(np.diff(slots, prepend=-1) > 0)
    on_edge = np.nan_to_num(margin, nan=np.inf) <= ZMP_EDGE_BAND_M
    changes = np.flatnonzero(np.diff(on_edge.astype(np.int8), prepend=0) != 0)
    ends = [len(t) - 1]
    if fall_time is not None:
        ends.append(min(int(np.searchsorted(t, fall_time)), len(t) - 1))
    return np.unique(np.concatenate([regular, changes, np.array(ends)]).astype(np.int64))


def _visual_geoms(model: mujoco.MjModel) -> NDArray[np.int64]:
    """The geoms a viewer draws: visual-only ones (no contacts) on the robot's bodies."""
    robot = model.geom_bodyid > 0
    shaped = np.isin(model.geom_type, list(_GEOM_TYPES))
    visual = (model.geom_contype == 0) & (model.geom_conaffinity == 0)
    chosen = np.flatnonzero(robot & shaped & visual)
    return chosen if len(chosen) else np.flatnonzero(robot & shaped)


def shape_bodies(model: mujoco.MjModel) -> list[int]:
    """The bodies that carry the shapes a viewer draws, in the order of their poses."""
    return sorted({int(model.geom_bodyid[g]) for g in _visual_geoms(model)})


def _shapes(model: mujoco.MjModel) -> tuple[list[int], list[dict[str, Any]], list[dict[str, Any]]]:
    """The bodies that carry shapes, the shapes (on those bodies) and the meshes."""
    geoms = _visual_geoms(model)
    bodies = shape_bodies(model)
    slot = {b: i for i, b in enumerate(bodies)}
    meshes: dict[int, int] = {}
    mesh_data: list[dict[str, Any]] = []
    shapes = []
    for g in geoms:
        kind = _GEOM_TYPES[int(model.geom_type[g])]
        shape = {
            "body": slot[int(model.geom_bodyid[g])],
            "type": kind,
            "size": model.geom_size[g].tolist(),
            "pos": model.geom_pos[g].tolist(),
            "quat": model.geom_quat[g].tolist(),
        }
        if kind == "mesh":
            mesh = int(model.geom_dataid[g])
            if mesh not in meshes:
                meshes[mesh] = len(mesh_data)
                mesh_data.append(_mesh(model, mesh))
            shape["mesh"] = meshes[mesh]
        shapes.append(shape)
    return bodies, shapes, mesh_data


def _mesh(model: mujoco.MjModel, mesh: int) -> dict[str, Any]:
    v0, nv = int(model.mesh_vertadr[mesh]), int(model.mesh_vertnum[mesh])
    f0, nf = int(model.mesh_faceadr[mesh]), int(model.mesh_facenum[mesh])
    faces = model.mesh_face[f0 : f0 + nf]
    wide = nv > np.iinfo(np.uint16).max
    return {
        "vertices": b64(model.mesh_vert[v0 : v0 + nv]),
        "faces": b64(faces, "<u4" if wide else "<u2"),
        "index": "uint32" if wide else "uint16",
    }


def poses(model: mujoco.MjModel, qpos: NDArray[np.float64], bodies: list[int]) -> dict[str, str]:
    """Each body's world position and quaternion (w, x, y, z) at each ``qpos`` row."""
    import mujoco

    data = mujoco.MjData(model)
    pos = np.empty((len(qpos), len(bodies), 3))
    quat = np.empty((len(qpos), len(bodies), 4))
    for i, q in enumerate(qpos):
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        pos[i] = data.xpos[bodies]
        quat[i] = data.xquat[bodies]
    return {"pos": b64(pos), "quat": b64(quat)}


def planned_qpos(pattern: Pattern, times: NDArray[np.float64]) -> NDArray[np.float64] | None:
    """The plan's whole-body pose at ``times`` (held at its last sample), or None."""
    if not _has_joints(pattern):
        return None
    assert pattern.q is not None and pattern.base_pos is not None
    assert pattern.base_quat is not None
    idx = np.searchsorted(pattern.t, times - 1e-9).clip(0, len(pattern) - 1)
    return np.hstack([pattern.base_pos[idx], pattern.base_quat[idx], pattern.q[idx]])


def _dcm(result: SimulationResult) -> NDArray[np.float64]:
    """The measured divergent component of motion ξ = c + ċ / ω, ω = √(g / z_c) [m]."""
    gravity = float(result.meta.get("gravity", 9.81))
    height = max(float(np.nanmean(result.com[:, 2])), 1e-3)
    velocity = np.gradient(result.com[:, :2], result.t, axis=0)
    return result.com[:, :2] + velocity / math.sqrt(gravity / height)


def _overlays(result: SimulationResult, idx: NDArray[np.int64]) -> dict[str, str]:
    """The overlays' values at the frames (NaN where there is none)."""
    cop = np.stack([result.zmp_left, result.zmp_right], axis=1)
    return {
        "polygon": b64(result.polygon[idx]),
        "zmp": b64(result.zmp[idx]),
        "zmp_ref": b64(result.zmp_ref[idx]),
        "com": b64(result.com[idx]),
        "dcm": b64(_dcm(result)[idx]),
        "force": b64(np.stack([result.grf_left, result.grf_right], axis=1)[idx]),
        "cop": b64(cop[idx]),
        "margin": b64(result.zmp_margin[idx]),
        "support": b64(result.support[idx], "<i4"),
    }


def _footsteps(
    phases: list[dict[str, Any]],
    soles: tuple[NDArray[np.float64], NDArray[np.float64]],
    landings: NDArray[np.float64],
    robot: dict[str, Any],
) -> dict[str, Any]:
    """Planned support soles (x, y, yaw, side: 0 left, 1 right) and landed touch-downs.

    Args:
        phases: the plan's phases (its single supports' ``sole_center`` and ``sole_yaw``).
        soles: (M, 3) the left and right sole positions: both stand at the first and the
            last sample.
        landings: (S, 10) the touch-downs (:data:`ezr.sim.footprints.LANDING_COLUMNS`).
        robot: the ``[robot]`` parameters (the sole's length and width).
    """
    sides = {"left": 0, "right": 1}
    planned = [
        [*ph["sole_center"][:2], float(ph.get("sole_yaw", 0.0)), sides[ph["support"]]]
        for ph in phases
        if ph.get("kind") == "single" and ph.get("sole_center") is not None
    ]
    for side, sole in enumerate(soles):  # standing, at both ends
        planned += [[*sole[0, :2].tolist(), 0.0, side], [*sole[-1, :2].tolist(), 0.0, side]]
    landed = [
        [float(row[0]), float(row[7]), float(row[8]), float(row[9]), int(row[1])]
        for row in landings
    ]
    return {
        "planned": planned,
        "landed": landed,
        "length": float(robot["foot_length_m"]),
        "width": float(robot["foot_width_m"]),
    }


def _series(result: SimulationResult) -> dict[str, Any]:
    """The plotted time series at the simulation's rate, by subplot."""
    deg = 180.0 / math.pi
    traces = [
        ("torso roll", 0, result.torso_roll * deg),
        ("torso pitch", 0, result.torso_pitch * deg),
        ("ZMP x", 1, result.zmp[:, 0]),
        ("ZMP x planned", 1, result.zmp_ref[:, 0]),
        ("ZMP y", 2, result.zmp[:, 1]),
        ("ZMP y planned", 2, result.zmp_ref[:, 1]),
        ("ZMP margin", 3, result.zmp_margin * 1e3),
        ("normal force left", 4, result.grf_left),
        ("normal force right", 4, result.grf_right),
    ]
    return {
        "t": b64(result.t),
        "rows": ["torso [deg]", "ZMP x [m]", "ZMP y [m]", "ZMP margin [mm]", "force [N]"],
        "traces": [{"name": n, "row": r, "y": b64(y)} for n, r, y in traces],
        "samples": len(result.t),
    }


def scene(
    result: SimulationResult,
    model: mujoco.MjModel,
    pattern: Pattern | None = None,
    fps: float = DEFAULT_FPS,
) -> dict[str, Any]:
    """Everything the replay page draws, JSON-ready (arrays as base64).

    Args:
        result: the simulated walk.
        model: its robot's MuJoCo model (the shapes; its ``nq`` must match ``qpos``).
        pattern: the plan, drawn as a ghost when given (and it has joint motion).
        fps: frames per second of walk (tips and the fall are kept besides).

    Raises:
        EzrError: the model does not fit the simulation's ``qpos``, or a bad ``fps``.
    """
    if result.qpos.shape[1] != model.nq:
        raise EzrError(
            f"the model has nq={model.nq} but the simulation's qpos has "
            f"{result.qpos.shape[1]} columns: not this walk's robot"
        )
    idx = frame_indices(result.t, result.zmp_margin, fps, result.fall_time)
    times = result.t[idx]
    planned = None if pattern is None else planned_qpos(pattern, times)
    params = result.meta["parameters"]
    common = _common(model, params, float(result.meta.get("mass", params["robot"]["mass_kg"])))
    bodies = [model.body(name).id for name in common["bodies"]]
    return {
        **common,
        "title": _title(result),
        "fall_time": result.fall_time,
        "fall_reason": result.meta.get("fall_reason"),
        "push": result.meta.get("push"),
        "has_ghost": planned is not None,
        "frames": {
            "count": len(idx),
            "t": b64(times),
            "body": poses(model, result.qpos[idx], bodies),
            "ghost": None if planned is None else poses(model, planned, bodies),
            **_overlays(result, idx),
        },
        "paths": {"zmp_ref": b64(result.zmp_ref[idx]), "com_ref": b64(result.com_ref[idx])},
        "footsteps": _footsteps(
            result.meta.get("phases", []),
            (result.sole_left, result.sole_right),
            result.landings,
            params["robot"],
        ),
        "series": _series(result),
        "live": False,
    }


def live_scene(model: mujoco.MjModel, pattern: Pattern, fps: float = DEFAULT_FPS) -> dict[str, Any]:
    """What a live view draws before the first frame: the robot, its plan, no frames yet.

    The frames come later, as :func:`poses` blocks with ``t`` and ``com``; there are no
    time series (the replay written at the end has them).
    """
    params = pattern.config.to_dict()
    step = max(1, round(1.0 / (fps * float(pattern.meta["dt"]))))
    return {
        **_common(model, params, float(pattern.meta["mass"])),
        "title": f"{pattern.robot}: {pattern.meta['steps']} steps, IAMR mode "
        f"'{pattern.meta['iamr_mode']}', live",
        "fall_time": None,
        "fall_reason": None,
        "push": None,
        "has_ghost": _has_joints(pattern),
        "frames": {"t": b64(np.zeros(0)), "count": 0, "body": None, "ghost": None},
        "paths": {
            "zmp_ref": b64(pattern.zmp_ref[::step]),
            "com_ref": b64(pattern.com_pos[::step]),
        },
        "footsteps": _footsteps(
            pattern.phases,
            (pattern.foot_left, pattern.foot_right),
            np.zeros((0, 10)),
            params["robot"],
        ),
        "series": None,
        "live": True,
    }


def _has_joints(pattern: Pattern) -> bool:
    """Whether the plan has its whole-body motion (joints and base pose): a ghost."""
    return pattern.q is not None and pattern.base_pos is not None and pattern.base_quat is not None


def _common(model: mujoco.MjModel, params: dict[str, Any], mass: float) -> dict[str, Any]:
    """The entries a replay and a live view share: the robot's shapes and figures."""
    bodies, shapes, meshes = _shapes(model)
    return {
        "robot": params["robot"]["name"],
        "color": ROBOT_COLOR,
        "mass": mass,
        "gravity": float(params["planner"]["gravity_mps2"]),
        "com_height": float(params["robot"]["com_height_m"]),
        "edge_band_m": ZMP_EDGE_BAND_M,
        "bodies": [model.body(b).name for b in bodies],
        "shapes": shapes,
        "meshes": meshes,
    }


def _title(result: SimulationResult) -> str:
    params = result.meta["parameters"]
    stabilizer = result.meta.get("stabilizer") or "none"
    profile = params["simulation"]["profile"]
    fell = f", fell at {result.fall_time:.2f} s" if result.fell and result.fall_time else ""
    return (
        f"{params['robot']['name']}: {result.meta.get('steps', '?')} steps, IAMR mode "
        f"'{result.iamr_mode}', stabilizer '{stabilizer}', profile '{profile}'{fell}"
    )
