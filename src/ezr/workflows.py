"""The jobs behind ``ezr simulate``, ``ezr compare`` and ``ezr demo``: which walks, which files.

Each walk runs through :mod:`ezr.walk` (plan → check → simulate → measure); these jobs
choose the walks and write their outputs through :func:`ezr.io.staged_directory`: files
appear in the output folder only once the whole job has succeeded.
"""

from __future__ import annotations

import dataclasses
import json
import sys
import time
from collections.abc import Callable, Collection, Mapping, Sequence
from pathlib import Path
from typing import Any

import ezr.walk as walk
from ezr.errors import ConfigError, EzrError
from ezr.io import staged_directory, write_json
from ezr.params import IAMR_MODES, Config
from ezr.pattern import Pattern
from ezr.report.side_by_side import FigureWorker
from ezr.report.tables import comparison_md, format_table
from ezr.robots.registry import demo_stabilizer, get_robot
from ezr.warm import KernelsBeside, stabilized_after_open_loop

__all__ = ["COMPARE_MODES", "compare", "demo", "simulate_pattern_file"]

#: The IAMR modes :func:`compare` and :func:`demo` show by default: the paper's, its
#: baseline, and the plan consistent with the whole robot.
COMPARE_MODES: tuple[str, ...] = ("euler", "zero", "multibody")

#: ``progress(fraction_done, what)``, fraction in [0, 1].
JobProgress = Callable[[float, str], None]


def _write_run(
    result: Any,
    folder: Path,
    extra: Mapping[str, Any] | None = None,
    replay: Pattern | bool = False,
    worker: FigureWorker | None = None,
) -> dict[str, Any]:
    """``sim.npz``, ``metrics.json`` (with ``extra`` entries) and the figures into ``folder``.

    With ``replay`` (True, or the walk's plan to draw as its ghost) also the browser
    replay, ``replay.html`` (:mod:`ezr.report.replay`); with ``worker``, the figures are
    left queued in it.
    """
    from ezr.report.sim_plots import plot_simulation

    folder.mkdir(parents=True, exist_ok=True)
    result.save(folder / "sim.npz")
    if replay is not False:
        from ezr.report.replay import REPLAY_NAME, write_replay

        write_replay(result, folder / REPLAY_NAME,
                     pattern=replay if isinstance(replay, Pattern) else None)  # fmt: skip
    metrics: dict[str, Any] = dict(extra or {})
    metrics.update(result.metrics())
    metrics["video"] = (
        Path(result.meta["video_path"]).name if result.meta.get("video_path") else None
    )
    write_json(folder / "metrics.json", metrics)
    plot_simulation(result, folder, worker)
    return metrics


def _planned_check(out_dir: Path) -> dict[str, Any]:
    """What ``ezr plan`` measured (the multibody ZMP) in ``out_dir/metrics.json``, if any."""
    previous = out_dir / "metrics.json"
    if not previous.is_file():
        return {}
    try:
        stored = json.loads(previous.read_text())
    except (OSError, ValueError):
        return {}
    if not isinstance(stored, dict):
        return {}
    return {k: v for k, v in stored.items() if k == "multibody_zmp"}


def simulate_commands(
    commands_path: str | Path,
    out_dir: str | Path,
    config: Config,
    *,
    video: bool = True,
    replay: bool = True,
) -> dict[str, Any]:
    """Walk a velocity command schedule, replanned online, and write its measurements.

    Writes into ``out_dir`` what :func:`simulate_pattern_file` writes (the replay's ghost
    is the first plan), the first plan as ``pattern.npz``, and in ``metrics.json`` the
    ``commands`` tracking, the replans' wall times (``replan_ms``: count, mean, max)
    and the failed replans.

    Raises:
        ConfigError: the commands file or the configuration is invalid.
        SimulationError: the simulation or the video failed.
    """
    from ezr.control.commands import read_commands

    commands = read_commands(commands_path)
    with staged_directory(out_dir) as stage:
        video_path = stage / "walk.mp4" if video else None
        done = walk.run_commands(config, commands, video_path=video_path)
        done.pattern.save(stage / "pattern.npz")
        costs = [1000.0 * c for c in done.result.meta["replan_costs_s"]]
        extra = {
            "commands": done.result.meta["commands"],
            "replan_ms": {
                "count": len(costs),
                "mean": sum(costs) / len(costs) if costs else None,
                "max": max(costs, default=None),
            },
            "replan_failures": done.result.meta["replan_failures"],
        }
        metrics = _write_run(done.result, stage, extra, done.pattern if replay else False)
    return metrics


def simulate_pattern_file(
    pattern_path: str | Path,
    out_dir: str | Path,
    *,
    video: bool = True,
    replay: bool = True,
    viewer: bool = False,
    config: Config | None = None,
    overrides: Mapping[str, Mapping[str, Any]] | None = None,
    live: Any = None,
) -> dict[str, Any]:
    """Simulate a saved pattern and write its measurements.

    Writes into ``out_dir``: ``sim.npz``, ``metrics.json``, ``grf.png``, ``torso.png``,
    ``com.png``, ``zmp.png`` (``stabilizer.png`` with a stabilizer), with ``replay`` the
    browser replay ``replay.html`` and, with ``video``, ``walk.mp4`` (``walk.gif`` if MP4
    writing fails). With ``viewer`` the walk is then
    replayed in the interactive viewer. ``config`` gives the ``[stabilizer]`` and
    ``[simulation]`` sections (the pattern's own by default), ``overrides`` values that
    replace some of them (``{"stabilizer": {"type": "dcm"}}``). ``live``, a
    :class:`ezr.report.live.LiveView`, shows the walk in a browser as it is simulated.

    Returns:
        The metrics (:meth:`ezr.sim.result.SimulationResult.metrics`).

    Raises:
        EzrError: the pattern cannot be read or has no joint angles.
        SimulationError: the simulation, the video or the viewer failed.
    """
    from ezr.sim.simulate import view

    pattern = Pattern.load(pattern_path)
    if pattern.q is None:
        raise EzrError(
            f"pattern file {str(pattern_path)!r} has no joint angles (q): run `ezr plan` first "
            "to compute them by inverse kinematics"
        )
    planned = _planned_check(Path(out_dir))  # kept when simulating into `ezr plan`'s folder
    loop = pattern.config if config is None else config
    loop = dataclasses.replace(
        pattern.config, stabilizer=loop.stabilizer, simulation=loop.simulation
    ).replace(**(overrides or {}))
    with staged_directory(out_dir) as stage:
        video_path = stage / "walk.mp4" if video else None
        if live is not None:
            live.begin(pattern)
        result, _ = walk.simulate(pattern, loop, video_path=video_path, watch=live)
        if live is not None:
            live.end(result)
        metrics = _write_run(result, stage, planned, pattern if replay else False)
    if viewer:
        view(pattern)
    return metrics


def _video_modes(video: bool | Collection[str], modes: Sequence[str]) -> set[str]:
    if isinstance(video, bool):
        return set(modes) if video else set()
    return set(video)


def _check_modes(modes: Sequence[str], stabilized: Sequence[str]) -> None:
    if not modes:
        raise ConfigError("modes=() is empty: give at least one IAMR mode")
    unknown = [m for m in modes if m not in IAMR_MODES]
    if unknown:
        raise ConfigError(f"modes={unknown} unknown: valid are {', '.join(IAMR_MODES)}")
    if len(set(modes)) != len(modes):
        raise ConfigError(f"modes={list(modes)} has duplicates")
    unknown = [m for m in stabilized if m not in modes]
    if unknown:
        raise ConfigError(f"stabilized={unknown} are not among modes={list(modes)}")


def compare(
    config: Config | None,
    out_dir: str | Path,
    *,
    modes: Sequence[str] = COMPARE_MODES,
    video: bool | Collection[str] = False,
    progress: JobProgress | None = None,
    stabilized: Sequence[str] = (),
    replay: bool = True,
) -> dict[str, dict[str, Any]]:
    """Plan and simulate the same walk in each IAMR mode, everything else equal.

    Every mode runs with ``config``'s stabilizer and simulation profile; each mode in
    ``stabilized`` also runs once more with the DCM stabilizer (the column and folder
    ``<mode>+dcm``, which holds that run's simulation outputs; its plan is the mode's).

    Writes ``out_dir/<mode>/`` (``pattern.npz``, ``sim.npz``, ``metrics.json``, the
    figures, ``replay.html`` with ``replay``, ``walk.mp4`` for the modes in ``video``),
    ``out_dir/torso_compare.png``,
    ``out_dir/iamr_compare.png`` (each planner's IAMR against the robot's centroidal L̇),
    ``out_dir/steps.png`` (torso roll and lateral CoP over the steady steps),
    ``out_dir/comparison.md`` and ``out_dir/metrics.json`` (one entry per mode).

    Args:
        config: the parameters (the paper's when None); its IAMR mode is replaced.
        out_dir: output folder.
        modes: IAMR modes to compare, the paper's (``euler``) first by convention.
        video: True for a video of every mode, False for none, or the modes to film.
        progress: called as ``progress(fraction_done, what)``.
        stabilized: modes to run once more with the DCM stabilizer.
        replay: write each run's browser replay (:mod:`ezr.report.replay`).

    Returns:
        ``{mode: metrics}`` (and ``{mode+dcm: metrics}``).

    Raises:
        ConfigError: an unknown mode.
        EzrError: planning or simulation failed.
    """
    from ezr.report.sim_plots import plot_iamr_compare, plot_step_traces, plot_torso_compare

    modes = list(modes)
    _check_modes(modes, stabilized)
    config = Config() if config is None else config
    runs = [(mode, mode, config) for mode in modes]
    dcm = config.replace(stabilizer={"type": "dcm"})
    runs += [(f"{mode}+dcm", mode, dcm) for mode in stabilized]
    # One figure worker for the whole job: each run's figures are drawn while the next
    # run is planned and simulated; the folder is committed once they are all written.
    with staged_directory(out_dir) as stage, FigureWorker() as worker:
        job = _Compare(config, _video_modes(video, modes), progress, runs, replay, worker)
        for i, (label, mode, run_config) in enumerate(runs):
            job.run(i, label, mode, run_config, stage / label)
        worker.submit(plot_torso_compare, job.results, stage / "torso_compare.png")
        worker.submit(plot_iamr_compare, {m: p.pattern for m, p in job.planned.items()},
                      stage / "iamr_compare.png")  # fmt: skip
        worker.submit(plot_step_traces, job.results, stage / "steps.png")
        write_json(stage / "metrics.json", job.metrics)
        (stage / "comparison.md").write_text(comparison_md(job.metrics, config), encoding="utf-8")
        job.report(len(runs) - 1, 0.9, "drawing the figures")
        worker.wait()
        job.report(len(runs), 0.0, "done")
    return job.metrics


class _Compare:
    """The walks of one :func:`compare`: each mode planned once, every run simulated."""

    def __init__(
        self,
        config: Config,
        filmed: set[str],
        progress: JobProgress | None,
        runs: list[tuple[str, str, Config]],
        replay: bool,
        worker: FigureWorker,
    ) -> None:
        self.robot, self.worker, self.replay = walk.models(config.robot.name), worker, replay
        self.beside = KernelsBeside(worker)
        self.config, self.filmed, self.progress = config, filmed, progress
        self.share = 1.0 / len(runs)
        self.stabilized_later = stabilized_after_open_loop([c for _, _, c in runs])
        self.planned: dict[str, walk.Planned] = {}
        self.results: dict[str, Any] = {}
        self.metrics: dict[str, dict[str, Any]] = {}

    def report(self, i: int, within: float, what: str) -> None:
        if self.progress is not None:
            self.progress(min(1.0, (i + within) * self.share), what)

    def run(self, i: int, label: str, mode: str, run_config: Config, folder: Path) -> None:
        """Plan ``mode`` (once: a '+dcm' run reuses the mode's plan) and simulate it."""
        from ezr.report.outputs import write_pattern_outputs

        self.report(i, 0.0, f"{label}: planning")
        planned = self.planned.get(mode)
        if planned is None:
            config = self.config.replace(planner={"iamr_mode": mode})
            # On a cold cache the IK (and a later run's stabilizer) compile beside it.
            hook = None if self.planned else self.beside.around_first_plan(
                config, lambda _: None, self.stabilized_later)  # fmt: skip
            planned = walk.plan(config, self.robot, hook)
            write_pattern_outputs(planned.pattern, folder, worker=self.worker)
            self.planned[mode] = planned

        def sim_progress(done: float, total: float) -> None:
            self.report(i, 0.1 + 0.7 * done / max(total, 1e-12), f"{label}: simulating")

        if run_config.stabilizer.type != "none":
            self.beside.stabilizer_compiled()
        result, _ = walk.simulate(
            planned.pattern,
            run_config,
            robot=self.robot,
            video_path=folder / "walk.mp4" if label in self.filmed else None,
            progress=sim_progress,
            worker=self.worker,  # the video rendered there, after the simulation
        )
        self.report(i, 0.8, f"{label}: writing")
        self.metrics[label] = _write_run(result, folder, {"multibody_zmp": planned.check},
                                         planned.pattern if self.replay else False,
                                         self.worker)  # fmt: skip
        self.results[label] = result


def demo(
    out_dir: str | Path = "out/demo",
    steps: int = 10,
    progress: bool = True,
    robot: str = "mari3",
    stabilizer: str | None = None,
    profile: str = "ideal",
    seed: int = 0,
    footsteps: str | Path | None = None,
    replay: bool = True,
) -> dict[str, Any]:
    """The paper's walk in the IAMR modes of :data:`COMPARE_MODES`, with a video of ``euler``.

    Writes everything :func:`compare` writes into ``out_dir`` (each run's ``replay.html``
    with ``replay``), with ``walk.mp4`` for mode ``euler``, and the ``multibody`` plan
    once more with the DCM stabilizer (column
    ``multibody+dcm``, unless ``stabilizer`` is already ``dcm``); shows a progress bar on
    stderr while it works. ``robot`` is the packaged robot (:mod:`ezr.robots`);
    ``stabilizer`` (:func:`~ezr.robots.registry.demo_stabilizer` when None), ``profile``
    and ``seed`` as ``[stabilizer] type`` and
    ``[simulation]``; ``footsteps``, a footstep list (CSV or TOML) walked instead of the
    straight walk (``[footsteps] file``; ``steps`` is then the list's).

    Returns:
        ``metrics`` (``{mode: metrics}``), ``table`` (:func:`format_table`),
        ``out_dir``, ``wall_time_s`` and ``note`` (why the modes run with the stabilizer,
        or why they fall; empty for neither).
    """
    if isinstance(steps, bool) or not isinstance(steps, int) or steps < 2:
        raise ConfigError(f"steps={steps!r} must be an integer >= 2")
    stabilizer, note = demo_stabilizer(robot, stabilizer)
    config = (
        get_robot(robot)
        .config()
        .replace(
            gait={"steps": steps},
            stabilizer={"type": stabilizer},
            simulation={"profile": profile, "seed": seed},
        )
    )
    if footsteps is not None:
        from ezr.planning.footstep_plan import footstep_plan

        config = config.replace(footsteps={"walk": "file", "file": str(footsteps)})
        footstep_plan(config)  # a bad list is refused before any work
    start = time.perf_counter()
    bar: Any = None
    callback: JobProgress | None = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(
            total=100,
            unit="%",
            desc="ezr demo",
            file=sys.stderr,
            leave=True,
            bar_format="{desc:<30} {percentage:3.0f}%|{bar}| {elapsed}<{remaining}",
        )

        def callback(fraction: float, what: str) -> None:
            bar.set_description_str(f"ezr demo: {what}", refresh=False)
            bar.update(max(0, round(100 * fraction) - bar.n))

    try:
        metrics = compare(config, out_dir, modes=COMPARE_MODES, video={"euler"},
                          progress=callback, replay=replay,
                          stabilized=() if stabilizer == "dcm" else ("multibody",))  # fmt: skip
    finally:
        if bar is not None:
            bar.close()
    return {
        "metrics": metrics,
        "table": format_table(metrics),
        "out_dir": str(out_dir),
        "wall_time_s": time.perf_counter() - start,
        "note": note,
    }
