"""One walk, one path: plan → check → simulate → measure.

Everything that runs a walk goes through here: ``ezr compare`` and ``ezr demo`` (one walk
per IAMR mode), ``ezr simulate`` (a saved pattern), the sweep's Dask task (one walk per
row) and the library (:func:`run`). A robot's MuJoCo models are loaded once per
process (:func:`models`); the stabilizer is built here from ``[stabilizer]``; the
outcome is one typed :class:`Walk`.

Example::

    from ezr import Config, walk

    done = walk.run(Config().replace(gait={"steps": 6}, planner={"iamr_mode": "multibody"}))
    print(done.metrics["fell"], done.check["rms_x_m"])
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ezr.errors import ConfigError
from ezr.params import Config, as_config
from ezr.pattern import Pattern

if TYPE_CHECKING:
    import mujoco

    from ezr.control.commands import Commands
    from ezr.control.dcm import DcmStabilizer
    from ezr.report.side_by_side import FigureWorker
    from ezr.sim.loop import Push
    from ezr.sim.perturb import Perturbation
    from ezr.sim.result import SimulationResult
    from ezr.sim.simulate import FrameWatch
    from ezr.sim.video import FrameRecorder

__all__ = [
    "Models",
    "Planned",
    "Walk",
    "make_stabilizer",
    "models",
    "plan",
    "run",
    "run_commands",
    "simulate",
]

#: ``progress(t_done_s, t_total_s)`` of the simulation, about every 0.1 s simulated.
SimProgress = Callable[[float, float], None]
#: Frame rate of a walk's video [1/s].
VIDEO_FPS = 30.0


@dataclass(frozen=True)
class Models:
    """A robot's two MuJoCo models.

    Attributes:
        planning: the bare robot: inverse kinematics, the multibody check, the
            stabilizer's model of the robot.
        scene: the robot on the floor, with light: what is simulated.
    """

    planning: mujoco.MjModel
    scene: mujoco.MjModel


@functools.cache
def models(robot: str) -> Models:
    """The packaged robot's models, loaded once per process (the sweep's workers too).

    Raises:
        ConfigError: no packaged robot of that name.
        SimulationError: its model does not compile.
    """
    from ezr.robots.model import load_model

    return Models(load_model(scene=False, robot=robot), load_model(scene=True, robot=robot))


@dataclass(frozen=True)
class Planned:
    """A planned walk with its joint motion, checked against the whole robot's dynamics.

    Attributes:
        pattern: the pattern, with ``q`` and the pelvis pose, and the multibody ZMP and
            centroidal L̇ of its motion among its ``extra`` arrays.
        check: :func:`ezr.pipeline.multibody_check`'s metrics: the plan's own multibody
            ZMP against ``zmp_ref`` [m], its margins, the IAMR correlation, …
    """

    pattern: Pattern
    check: dict[str, Any]


@dataclass(frozen=True)
class Walk:
    """A walk planned, checked, simulated and measured.

    Attributes:
        config: every parameter of the walk.
        pattern: the planned pattern (see :class:`Planned`).
        check: the plan's multibody check (see :class:`Planned`).
        result: the simulation's measurements.
        push: the push applied, in the walk's time line (None without one).
    """

    config: Config
    pattern: Pattern
    check: dict[str, Any]
    result: SimulationResult
    push: Push | None = None

    @property
    def metrics(self) -> dict[str, Any]:
        """The plan's check (``multibody_zmp``) and the simulation's metrics."""
        return {"multibody_zmp": self.check, **self.result.metrics()}


def plan(
    config: Config,
    robot: Models | None = None,
    planned: Callable[[Pattern], None] | None = None,
) -> Planned:
    """Plan ``config``'s walk with its joint motion and check it against the whole robot.

    Args:
        config: the parameters.
        robot: the robot's models (:func:`models` of ``config.robot.name`` when None).
        planned: called with a one-body mode's plan before its joint motion is solved
            (:func:`ezr.pipeline.plan_pattern`).

    Raises:
        ConfigError, ConvergenceError, KinematicsError: the walk cannot be planned; the
            message names the parameters that set it.
    """
    from ezr.pipeline import multibody_check, plan_pattern, with_multibody

    robot = models(config.robot.name) if robot is None else robot
    pattern = plan_pattern(config, model=robot.planning, planned=planned)
    mb, check = multibody_check(pattern, robot.planning)
    return Planned(with_multibody(pattern, mb), check)


def make_stabilizer(config: Config, robot: Models | None = None) -> DcmStabilizer | None:
    """The stabilizer ``config.stabilizer`` asks for (None for ``type = "none"``).

    Args:
        config: the parameters (``[stabilizer]`` and the robot's name).
        robot: the robot's models; the stabilizer's model of the robot is the bare
            planning model.
    """
    if config.stabilizer.type == "none":
        return None
    from ezr.control.dcm import DcmStabilizer

    robot = models(config.robot.name) if robot is None else robot
    return DcmStabilizer(config.stabilizer, robot=config.robot.name, model=robot.planning)


def simulate(
    pattern: Pattern,
    config: Config | None = None,
    *,
    robot: Models | None = None,
    perturb: Perturbation | None = None,
    video_path: str | Path | None = None,
    progress: SimProgress | None = None,
    watch: FrameWatch | None = None,
    worker: FigureWorker | None = None,
) -> tuple[SimulationResult, Push | None]:
    """Play ``pattern`` in MuJoCo with ``config``'s stabilizer and simulation profile.

    Args:
        pattern: a pattern with joint motion.
        config: ``[stabilizer]`` and ``[simulation]`` (the pattern's own when None).
        robot: the pattern's robot's models (:func:`models` when None).
        perturb: changes to the simulated world and a push (none when None).
        video_path: write a video of the walk here.
        progress: called as ``progress(t_done_s, t_total_s)``.
        watch: called as ``watch(data, t)`` before every control step (a live view).
        worker: the video is rendered there after the simulation, its frames' poses
            recorded during it (where the worker renders:
            :attr:`ezr.report.side_by_side.FigureWorker.renders`, MP4 is written, and
            the scene is the packaged one, unperturbed).

    Returns:
        The measurements and the push applied (None without one).

    Raises:
        ConfigError: a perturbation does not fit the walk or the model.
        SimulationError: the simulation or the video failed.
    """
    from ezr.sim.profile import get_profile
    from ezr.sim.simulate import simulate as simulate_pattern

    config = pattern.config if config is None else config
    robot = models(pattern.robot) if robot is None else robot
    profile = get_profile(config.simulation.profile)
    if perturb is not None and perturb.sole_timeconst_s and profile.contact_timeconst_s:
        raise ConfigError(
            f"perturb.sole_timeconst_s={perturb.sole_timeconst_s} with [simulation] "
            f"profile={profile.name!r}: the profile sets the soles' contact itself "
            f"({profile.contact_timeconst_s} s); vary it on the ideal profile"
        )
    if perturb is not None and perturb.joint_compliance_rad_per_nm and profile.backlash_rad:
        raise ConfigError(
            f"perturb.joint_compliance_rad_per_nm={perturb.joint_compliance_rad_per_nm} with "
            f"[simulation] profile={profile.name!r}, whose gears have backlash: vary one"
        )
    if perturb is not None and (perturb.sensor_delay_ticks or perturb.backlash_rad
                                or perturb.joint_compliance_rad_per_nm):  # fmt: skip
        profile = dataclasses.replace(
            profile,
            delay_ticks=profile.delay_ticks + perturb.sensor_delay_ticks,
            backlash_rad=profile.backlash_rad + perturb.backlash_rad,
            joint_compliance_rad_per_nm=perturb.joint_compliance_rad_per_nm
            or profile.joint_compliance_rad_per_nm,
        )
    scene = robot.scene if perturb is None else perturb.apply(robot.scene)
    push = None if perturb is None else perturb.push(pattern, scene)
    frames = _recorder(worker, video_path, robot is models(pattern.robot) and perturb is None)
    result = simulate_pattern(
        pattern,
        model=scene,
        stabilizer=make_stabilizer(config, robot),
        profile=profile,
        seed=config.simulation.seed,
        push=push,
        video_path=None if frames is not None else video_path,
        video_fps=VIDEO_FPS,
        progress=progress,
        watch=watch,
        frames=frames,
    )
    if frames is not None and worker is not None and video_path is not None:
        _render_beside(worker, frames, pattern.robot, result, Path(video_path).with_suffix(".mp4"))
    return result, push


def _recorder(
    worker: FigureWorker | None, video_path: str | Path | None, packaged: bool
) -> FrameRecorder | None:
    """A recorder of the video's frames, where the video is rendered in ``worker``.

    Rendered there on the packaged scene: only where that is the one simulated
    (``packaged``), the worker renders and MP4 is written; else None.
    """
    from ezr.sim.video import FrameRecorder, mp4_writes

    if video_path is None or worker is None or not worker.renders or not packaged:
        return None
    return FrameRecorder(VIDEO_FPS) if mp4_writes() else None


def _render_beside(
    worker: FigureWorker, frames: FrameRecorder, robot: str, result: SimulationResult, path: Path
) -> None:
    """Queue the video of ``frames`` in ``worker``; the result names its file."""
    from ezr.sim.video import write_video

    worker.submit(write_video, robot, frames.poses(), path, VIDEO_FPS, draws=False)
    result.meta["video_path"] = str(path)


def run(
    config: Config | None = None,
    *,
    perturb: Perturbation | None = None,
    video_path: str | Path | None = None,
    progress: SimProgress | None = None,
) -> Walk:
    """Plan, check, simulate and measure one walk.

    Args:
        config: every parameter (the built-in defaults when None).
        perturb: changes to the simulated world and a push
            (:class:`ezr.sim.perturb.Perturbation`).
        video_path: write a video of the walk here.
        progress: called as ``progress(t_done_s, t_total_s)`` while simulating.

    Raises:
        EzrError: the walk cannot be planned or simulated (the message says why).
    """
    config = as_config(config)
    robot = models(config.robot.name)
    planned = plan(config, robot)
    result, push = simulate(
        planned.pattern,
        config,
        robot=robot,
        perturb=perturb,
        video_path=video_path,
        progress=progress,
    )
    return Walk(config, planned.pattern, planned.check, result, push)


def run_commands(
    config: Config,
    commands: Commands,
    *,
    video_path: str | Path | None = None,
    progress: SimProgress | None = None,
    push: Push | None = None,
) -> Walk:
    """Walk a velocity command schedule, replanned online at every touch-down.

    The first plan is the whole schedule's from standing; at every touch-down the next
    ``commands.horizon_steps`` are replanned from the stabilizer's estimate
    (:class:`ezr.control.replan.Replanner`). The result's ``meta`` holds
    ``replan_costs_s`` (every replan's wall time), ``replan_failures`` (replans that
    left the last plan in place, and why) and ``commands`` (the tracking of
    the command: :func:`ezr.control.command_tracking.command_tracking`). A step timing
    hold (:mod:`ezr.control.step_timing`) delays the touch-downs to come, and their
    replans with them. ``push``: an external force during the walk.

    Raises:
        ConfigError: no stabilizer (replanning reads its estimate), or the schedule
            cannot be walked within the step limits.
    """
    from ezr.control.command_tracking import command_tracking
    from ezr.control.replan import Replanner
    from ezr.errors import ConfigError
    from ezr.robots.leg_ik import make_ik
    from ezr.sim.simulate import simulate as simulate_pattern

    config = as_config(config)
    if config.stabilizer.type != "dcm":
        raise ConfigError(
            f"[stabilizer] type={config.stabilizer.type!r}: walking velocity commands needs "
            "type='dcm' (each replan starts from its estimate of the robot's state)"
        )
    robot = models(config.robot.name)
    ik = make_ik(robot.planning, config.robot.name)
    replanner = Replanner(config, commands, ik, robot.planning)
    pattern = replanner.first_pattern()
    result = simulate_pattern(
        pattern,
        model=robot.scene,
        stabilizer=make_stabilizer(config, robot),
        profile=config.simulation.profile,
        seed=config.simulation.seed,
        video_path=video_path,
        progress=progress,
        push=push,
        replanner=replanner,
    )
    result.meta["replan_costs_s"] = list(replanner.costs_s)
    result.meta["replan_failures"] = [f"tick {k}: {text}" for k, text in replanner.failures]
    result.meta["commands"] = command_tracking(commands, result)
    return Walk(config, pattern, {}, result)
