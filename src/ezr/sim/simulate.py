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

import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ezr.errors import SimulationError
from ezr.pattern import Pattern
from ezr.sim.geometry import signed_distance_to_polygon, support_polygons
from ezr.sim.loop import (
    CONTROL_DT_S,
    FALL_COM_HEIGHT_RATIO,
    FALL_TILT_RAD,
    TAIL_S,
    ProgressCallback,
    Push,
    Replanning,
    Stabilizer,
    _ClosedLoop,
)
from ezr.sim.measure import measurements
from ezr.sim.profile import Profile, get_profile
from ezr.sim.result import METRIC_KEYS, ZMP_EDGE_BAND_M, ZMP_EDGE_TOL_M, SimulationResult
from ezr.sim.video import FrameRecorder, _Video, view

if TYPE_CHECKING:
    from collections.abc import Callable

    import mujoco

    #: What sees the simulation as it runs: ``watch(data, t)`` before each control step.
    FrameWatch = Callable[[mujoco.MjData, float], None]

__all__ = [
    "CONTROL_DT_S",
    "FALL_COM_HEIGHT_RATIO",
    "FALL_TILT_RAD",
    "METRIC_KEYS",
    "TAIL_S",
    "ZMP_EDGE_BAND_M",
    "ZMP_EDGE_TOL_M",
    "Push",
    "SimulationResult",
    "Stabilizer",
    "signed_distance_to_polygon",
    "simulate",
    "support_polygons",
    "view",
]


def _meta(pattern: Pattern, loop: _ClosedLoop, stabilizer: Stabilizer | None) -> dict[str, Any]:
    gains = (
        None
        if stabilizer is None
        else {k: v if isinstance(v, bool) else float(v) for k, v in stabilizer.gains.items()}
    )
    return {
        "iamr_mode": pattern.meta.get("iamr_mode", "unknown"),
        "steps": int(pattern.meta.get("steps", pattern.config.gait.steps)),
        "parameters": pattern.config.to_dict(),
        "stabilizer": None if stabilizer is None else str(stabilizer.name),
        "stabilizer_gains": gains,
        "profile": loop.profile.name,
        "seed": loop.seed,
        "push": None if loop.push is None else loop.push.to_dict(),
        "phases": pattern.phases,
        "mass": float(sum(loop.model.body_mass)),
        "gravity": float(-loop.model.opt.gravity[2]),
        "leg_length": pattern.config.robot.leg_length_m,
        "t_walk_end": loop.t_walk_end,
        "tail_s": TAIL_S,
        "timestep": float(loop.model.opt.timestep),
        "control_dt": CONTROL_DT_S,
    }


def _raw_records(loop: _ClosedLoop) -> dict[str, NDArray[np.float64]]:
    """Zeroed buffers of the raw per-step records (see :func:`_record`)."""
    n_total = len(loop)
    return {
        "cop": np.zeros((n_total, 9)),
        "torso_xmat": np.zeros((n_total, 9)),
        "com": np.zeros((n_total, 3)),
        "sole_pos": np.zeros((n_total, 2, 3)),
        "sole_mat": np.zeros((n_total, 2, 9)),
        "geom_pos": np.zeros((n_total, 2, 3)),
        "geom_mat": np.zeros((n_total, 2, 9)),
        "qpos": np.zeros((n_total, loop.model.nq)),
        "actuator_force": np.zeros((n_total, loop.model.nu)),
    }


def _record(
    loop: _ClosedLoop, raw: dict[str, NDArray[np.float64]], k: int, qpos: NDArray[np.float64]
) -> None:
    """Record step ``k``: contacts, torso, CoM, soles, foot boxes and ``qpos`` (before it)."""
    d = loop.data
    sites = list(loop.sole_sites)
    geoms = list(loop.foot_geoms)
    raw["cop"][k] = loop.contact_cop()
    raw["qpos"][k] = qpos
    raw["torso_xmat"][k] = d.site_xmat[loop.torso_site]
    raw["com"][k] = d.subtree_com[loop.pelvis]
    raw["sole_pos"][k] = d.site_xpos[sites]
    raw["sole_mat"][k] = d.site_xmat[sites]
    raw["geom_pos"][k] = d.geom_xpos[geoms]
    raw["geom_mat"][k] = d.geom_xmat[geoms]
    raw["actuator_force"][k] = d.actuator_force


def _fall_reason(loop: _ClosedLoop, raw: dict[str, NDArray[np.float64]], k: int) -> str | None:
    """Why step ``k``'s records are a fall (torso tilt, CoM height), or None."""
    if raw["torso_xmat"][k, 8] < loop.cos_tilt:
        return "torso tilt above 30 deg"
    if raw["com"][k, 2] < FALL_COM_HEIGHT_RATIO * loop.com_ref[k, 2]:
        return "CoM below 60 % of the reference height"
    return None


def _run(
    loop: _ClosedLoop,
    raw: dict[str, NDArray[np.float64]],
    video: _Video | FrameRecorder | None,
    progress: ProgressCallback | None,
    stop_on_fall: bool,
    watch: FrameWatch | None = None,
) -> tuple[int, float | None, str | None]:
    """Step the loop to its end (or a fall), recording; the steps recorded, fall time, reason.

    Raises:
        SimulationError: the simulation became unstable (MuJoCo's bad accelerations).
    """
    import mujoco

    d = loop.data
    n_total = len(loop)
    report_every = max(1, round(0.1 / CONTROL_DT_S))
    t_total = float(loop.t[-1] - loop.t[0])
    fall_time: float | None = None
    fall_reason = None
    n = 0
    for k in range(n_total):
        if video is not None:
            video.maybe_frame(d, float(loop.t[k]))
        if watch is not None:
            watch(d, float(loop.t[k]))
        qpos_before = d.qpos.copy()
        loop.step()
        # Derived quantities now describe the state at t[k] (see _ClosedLoop.step).
        if d.warning[mujoco.mjtWarning.mjWARN_BADQACC].number > 0:
            raise SimulationError(
                f"the simulation became unstable at t={loop.t[k]:.3f} s (bad accelerations)"
            )
        _record(loop, raw, k, qpos_before)
        n = k + 1
        if fall_time is None:
            fall_reason = _fall_reason(loop, raw, k)
            if fall_reason is not None:
                fall_time = float(loop.t[k])
                if stop_on_fall:
                    break
        loop.finish_step()
        if progress is not None and (k % report_every == 0 or k == n_total - 1):
            progress(float(loop.t[k] - loop.t[0]), t_total)
    return n, fall_time, fall_reason


def _video(
    model: mujoco.MjModel, video_path: str | Path | None, fps: float, frames: FrameRecorder | None
) -> _Video | FrameRecorder | None:
    """The run's video rendered during it, its frames recorded for after it, or None."""
    if video_path is None:
        return frames
    if frames is not None:
        raise SimulationError(
            f"video_path={str(video_path)!r} and frames: give one (a video rendered during "
            "the run, or its frames' poses recorded to render after it)"
        )
    return _Video(model, Path(video_path), fps)


def simulate(
    pattern: Pattern,
    *,
    model: mujoco.MjModel | None = None,
    video_path: str | Path | None = None,
    video_fps: float = 30,
    stabilizer: Stabilizer | None = None,
    profile: Profile | str = "ideal",
    seed: int = 0,
    push: Push | None = None,
    progress: ProgressCallback | None = None,
    stop_on_fall: bool = True,
    replanner: Replanning | None = None,
    watch: FrameWatch | None = None,
    frames: FrameRecorder | None = None,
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
        stabilizer: a feedback controller on the servo targets that reads the robot's
            sensors (e.g. :class:`ezr.control.dcm.DcmStabilizer`); None (the paper's
            open-loop pattern tracking) by default.
        profile: ``ideal`` (the nominal model, exact sensors) or ``hardware`` (see
            :mod:`ezr.sim.profile`), by name or as a :class:`~ezr.sim.profile.Profile`.
        seed: seed of the profile's random draws (model errors, sensor noise).
        push: an external force on a body for a while (:class:`~ezr.sim.loop.Push`).
        progress: called as ``progress(t_done_s, t_total_s)`` about every 0.1 s of
            simulated time.
        stop_on_fall: stop at the first detected fall (the default); when false the
            fall is recorded and the run goes on to the end (for benchmarks).
        replanner: replans the walk online from the stabilizer's estimate
            (:class:`ezr.control.replan.Replanner`; needs ``stabilizer``).
        watch: called as ``watch(data, t)`` before every control step (a live view,
            :class:`ezr.report.live.LiveView`); it must not change ``data``.
        frames: records the poses of a video's frames, to render after the run
            (:func:`ezr.sim.video.write_video`), instead of ``video_path``'s rendering
            during it.

    Returns:
        The measurements. A fall (torso tilt above 30° or CoM below 60 % of the
        reference height) stops the run and sets ``fell`` and ``fall_time``.

    Raises:
        PatternError: the pattern's arrays or meta are invalid (non-finite joint
            targets, wrong shapes, time not increasing, …).
        SimulationError: the pattern has no joint angles, the model does not fit it, or
            the simulation became unstable; ``video_path`` and ``frames`` are both given.
    """
    wall0 = time.perf_counter()
    if isinstance(profile, str):
        profile = get_profile(profile)
    loop = _ClosedLoop(pattern, model, stabilizer, profile, seed, push, replanner)
    video = _video(loop.model, video_path, video_fps, frames)
    raw = _raw_records(loop)
    ok = False
    try:
        n, fall_time, fall_reason = _run(loop, raw, video, progress, stop_on_fall, watch)
        ok = True
    finally:
        video_file = video.close(keep=ok) if isinstance(video, _Video) else None
    fell = fall_time is not None
    meta = _meta(pattern, loop, stabilizer)
    meta["fall_reason"] = fall_reason
    meta["video_path"] = None if video_file is None else str(video_file)
    control = stabilizer.log(n) if stabilizer is not None else {}
    if "foot_offset" in control:
        raw["foot_offset"] = control["foot_offset"]
    result = measurements(loop, n, raw, fell, fall_time, meta)
    result.control = control
    result.meta["wall_time_s"] = time.perf_counter() - wall0
    return result
