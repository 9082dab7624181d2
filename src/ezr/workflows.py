"""End-to-end simulation jobs behind ``ezr simulate``, ``ezr compare`` and ``ezr demo``.

Each job writes its outputs through :func:`ezr.io.staged_directory`: files appear in the
output folder only once the whole job has succeeded.
"""

from __future__ import annotations

import json
import sys
import time
from collections.abc import Callable, Collection, Mapping, Sequence
from pathlib import Path
from typing import Any

from ezr.errors import EzrError
from ezr.io import staged_directory, write_json
from ezr.params import IAMR_MODES, Config
from ezr.pattern import Pattern

__all__ = [
    "COMPARE_MODES",
    "PLAN_ROWS",
    "SUMMARY_ROWS",
    "compare",
    "demo",
    "format_table",
    "make_stabilizer",
    "simulate_pattern_file",
]

#: The figures of merit shown by :func:`format_table`: key, label, unit, scale, format.
SUMMARY_ROWS: tuple[tuple[str, str, str, float, str], ...] = (
    ("fell", "fell", "", 1.0, ""),
    ("time_walked_s", "time walked", "s", 1.0, ".2f"),
    ("distance_m", "distance (CoM x)", "m", 1.0, ".3f"),
    ("mean_speed_mps", "mean speed", "m/s", 1.0, ".3f"),
    ("zmp_inside_support_ratio", "ZMP inside support polygon", "%", 100.0, ".1f"),
    ("zmp_on_edge_ratio", "ZMP on polygon edge (tipping)", "%", 100.0, ".1f"),
    ("zmp_min_margin_m", "ZMP min margin", "mm", 1000.0, ".1f"),
    ("swing_contact_ratio", "swing foot on the floor", "%", 100.0, ".1f"),
    ("torso_roll_pp_deg", "torso roll p-p (steady)", "deg", 1.0, ".2f"),
    ("torso_pitch_pp_deg", "torso pitch p-p (steady)", "deg", 1.0, ".2f"),
    ("torso_roll_max_deg", "torso |roll| max", "deg", 1.0, ".2f"),
    ("torso_pitch_max_deg", "torso |pitch| max", "deg", 1.0, ".2f"),
    ("torso_yaw_max_deg", "torso |yaw| max (heading)", "deg", 1.0, ".1f"),
    ("com_rms_error_m", "CoM RMS error (horizontal)", "mm", 1000.0, ".1f"),
    ("slip_max_m", "max foot slip", "mm", 1000.0, ".1f"),
    ("foot_tilt_max_deg", "support foot tilt max", "deg", 1.0, ".2f"),
    ("airborne_s", "both feet off the floor", "ms", 1000.0, ".0f"),
    ("normal_force_peak_ratio", "floor normal force peak", "× weight", 1.0, ".2f"),
)

#: Rows of :func:`format_table` from the plan's multibody check: key, label, axis.
PLAN_ROWS: tuple[tuple[str, str, int], ...] = (
    ("rms_x_m", "plan: multibody ZMP error RMS x [mm]", 0),
    ("rms_y_m", "plan: multibody ZMP error RMS y [mm]", 0),
    ("max_x_m", "plan: multibody ZMP error max x [mm]", 0),
    ("double_support_margin_min_m", "plan: double-support ZMP margin [mm]", 0),
    ("iamr_correlation", "plan: IAMR vs robot L̇x, correlation", 0),
    ("iamr_correlation", "plan: IAMR vs robot L̇y, correlation", 1),
)

#: The IAMR modes :func:`compare` and :func:`demo` show by default: the paper's, its
#: baseline, and the plan consistent with the whole robot.
COMPARE_MODES: tuple[str, ...] = ("euler", "zero", "multibody")

#: ``progress(fraction_done, what)``, fraction in [0, 1].
JobProgress = Callable[[float, str], None]


def _cell(value: Any, scale: float, fmt: str) -> str:
    if value is None:
        return "n/a"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, int | float):
        return format(float(value) * scale, fmt) if fmt else str(value)
    return str(value)


def format_table(
    metrics_by_mode: Mapping[str, Mapping[str, Any]], *, markdown: bool = False
) -> str:
    """A table of the main metrics, one column per IAMR mode.

    Args:
        metrics_by_mode: ``{mode: SimulationResult.metrics()}``.
        markdown: a Markdown table instead of aligned plain text.

    Returns:
        The table, without a trailing newline.
    """
    modes = list(metrics_by_mode)
    header = ["metric", *modes]
    rows = []
    for key, label, unit, scale, fmt in SUMMARY_ROWS:
        name = f"{label} [{unit}]" if unit else label
        cells = [_cell(metrics_by_mode[m].get(key), scale, fmt) for m in modes]
        if key == "fell":
            cells = [
                c + (f" (t={metrics_by_mode[m]['fall_time_s']:.2f} s)" if c == "yes" else "")
                for c, m in zip(cells, modes, strict=True)
            ]
        rows.append([name, *cells])
    for key, label, axis in PLAN_ROWS:
        cells = []
        for m in modes:
            value = metrics_by_mode[m].get("multibody_zmp", {}).get(key)
            if isinstance(value, list):
                value = value[axis]
            if value is None:
                cells.append("n/a")
            elif key.endswith("_m"):
                cells.append(f"{value * 1000:.2f}")
            else:
                cells.append(f"{value:+.3f}")
        if any(c != "n/a" for c in cells):
            rows.append([label, *cells])
    stabilizers = [str(metrics_by_mode[m].get("stabilizer")) for m in modes]
    rows.append(["stabilizer", *("none" if s == "None" else s for s in stabilizers)])
    rows.append(["profile", *(str(metrics_by_mode[m].get("profile", "ideal")) for m in modes)])
    rows.append(["steps", *(_cell(metrics_by_mode[m].get("steps"), 1.0, "") for m in modes)])
    if markdown:
        lines = [
            "| " + " | ".join(header) + " |",
            "|" + "|".join(["---"] + [":-:"] * len(modes)) + "|",
        ]
        lines += ["| " + " | ".join(r) + " |" for r in rows]
        return "\n".join(lines)
    widths = [max(len(r[i]) for r in [header, *rows]) for i in range(len(header))]
    fmt_row = "  ".join(
        f"{{:<{widths[0]}}}" if i == 0 else f"{{:>{w}}}" for i, w in enumerate(widths)
    )
    lines = [fmt_row.format(*header), "  ".join("-" * w for w in widths)]
    lines += [fmt_row.format(*r) for r in rows]
    return "\n".join(lines)


def _write_run(result: Any, folder: Path, extra: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """``sim.npz``, ``metrics.json`` (with ``extra`` entries) and the figures into ``folder``."""
    from ezr.report.sim_plots import plot_simulation

    folder.mkdir(parents=True, exist_ok=True)
    result.save(folder / "sim.npz")
    metrics: dict[str, Any] = dict(extra or {})
    metrics.update(result.metrics())
    metrics["video"] = (
        Path(result.meta["video_path"]).name if result.meta.get("video_path") else None
    )
    write_json(folder / "metrics.json", metrics)
    plot_simulation(result, folder)
    return metrics


def simulate_pattern_file(
    pattern_path: str | Path,
    out_dir: str | Path,
    *,
    video: bool = True,
    viewer: bool = False,
    config: Config | None = None,
    overrides: Mapping[str, Mapping[str, Any]] | None = None,
) -> dict[str, Any]:
    """Simulate a saved pattern and write its measurements.

    Writes into ``out_dir``: ``sim.npz``, ``metrics.json``, ``grf.png``, ``torso.png``,
    ``com.png``, ``zmp.png`` (``stabilizer.png`` with a stabilizer) and, with ``video``,
    ``walk.mp4`` (``walk.gif`` if MP4 writing fails). With ``viewer`` the walk is then
    replayed in the interactive viewer. ``config`` gives the ``[stabilizer]`` and
    ``[simulation]`` sections (the pattern's own by default), ``overrides`` values that
    replace some of them (``{"stabilizer": {"type": "dcm"}}``).

    Returns:
        The metrics (:meth:`ezr.sim.simulate.SimulationResult.metrics`).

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
    # Keep what `ezr plan` measured (the multibody ZMP) when simulating into its folder.
    previous = Path(out_dir) / "metrics.json"
    planned: dict[str, Any] = {}
    if previous.is_file():
        try:
            planned = {k: v for k, v in json.loads(previous.read_text()).items()
                       if k == "multibody_zmp"}  # fmt: skip
        except (OSError, ValueError):
            planned = {}
    if config is None:
        from ezr.config_file import config_from_dict

        stored = pattern.meta.get("config", {})
        config = config_from_dict(
            {k: v for k, v in stored.items() if k in ("stabilizer", "simulation")}
        )
    config = config.replace(robot={"name": pattern.robot}, **(overrides or {}))
    with staged_directory(out_dir) as stage:
        result = _simulate(pattern, config, video_path=stage / "walk.mp4" if video else None)
        metrics = _write_run(result, stage, planned)
    if viewer:
        view(pattern)
    return metrics


def _simulate(pattern: Pattern, config: Config, **kwargs: Any) -> Any:
    """:func:`ezr.sim.simulate.simulate` with ``config``'s stabilizer and profile."""
    from ezr.sim.simulate import simulate

    return simulate(
        pattern,
        stabilizer=make_stabilizer(config),
        profile=config.simulation.profile,
        seed=config.simulation.seed,
        **kwargs,
    )


def make_stabilizer(config: Config, model: Any = None) -> Any:
    """The stabilizer ``config.stabilizer`` asks for (None for ``type = "none"``).

    ``model`` is the controller's model of the robot (the bare planning model, loaded
    when omitted).
    """
    if config.stabilizer.type == "none":
        return None
    from ezr.control.dcm import DcmStabilizer

    return DcmStabilizer(config.stabilizer, robot=config.robot.name, model=model)


def _video_modes(video: bool | Collection[str], modes: Sequence[str]) -> set[str]:
    if isinstance(video, bool):
        return set(modes) if video else set()
    return set(video)


def compare(
    config: Config | None,
    out_dir: str | Path,
    *,
    modes: Sequence[str] = COMPARE_MODES,
    video: bool | Collection[str] = False,
    progress: JobProgress | None = None,
    stabilized: Sequence[str] = (),
) -> dict[str, dict[str, Any]]:
    """Plan and simulate the same walk in each IAMR mode, everything else equal.

    Every mode runs with ``config``'s stabilizer and simulation profile; each mode in
    ``stabilized`` also runs once more with the DCM stabilizer (the column and folder
    ``<mode>+dcm``, which holds that run's simulation outputs; its plan is the mode's).

    Writes ``out_dir/<mode>/`` (``pattern.npz``, ``sim.npz``, ``metrics.json``, the
    figures, ``walk.mp4`` for the modes in ``video``), ``out_dir/torso_compare.png``,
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

    Returns:
        ``{mode: metrics}`` (and ``{mode+dcm: metrics}``).

    Raises:
        ConfigError: an unknown mode.
        EzrError: planning or simulation failed.
    """
    from ezr.errors import ConfigError
    from ezr.pipeline import plan_and_check
    from ezr.report.outputs import write_pattern_outputs
    from ezr.report.sim_plots import plot_iamr_compare, plot_step_traces, plot_torso_compare

    modes = list(modes)
    if not modes:
        raise ConfigError("modes=() is empty: give at least one IAMR mode")
    unknown = [m for m in modes if m not in IAMR_MODES]
    if unknown:
        raise ConfigError(f"modes={unknown} unknown: valid are {', '.join(IAMR_MODES)}")
    if len(set(modes)) != len(modes):
        raise ConfigError(f"modes={modes} has duplicates")
    config = Config() if config is None else config
    filmed = _video_modes(video, modes)
    unknown = [m for m in stabilized if m not in modes]
    if unknown:
        raise ConfigError(f"stabilized={unknown} are not among modes={modes}")

    runs = [(mode, mode, config) for mode in modes]
    dcm = config.replace(stabilizer={"type": "dcm"})
    runs += [(f"{mode}+dcm", mode, dcm) for mode in stabilized]
    share = 1.0 / len(runs)

    def report(i: int, within: float, what: str) -> None:
        if progress is not None:
            progress(min(1.0, (i + within) * share), what)

    results: dict[str, Any] = {}
    patterns: dict[str, Pattern] = {}
    metrics: dict[str, dict[str, Any]] = {}
    with staged_directory(out_dir) as stage:
        for i, (label, mode, run_config) in enumerate(runs):
            report(i, 0.0, f"{label}: planning")
            folder = stage / label
            if mode in patterns:  # a '+dcm' run: the plan (and its files) are the mode's
                pattern, checked = patterns[mode], metrics[mode]["multibody_zmp"]
            else:
                pattern, multibody = plan_and_check(config.replace(planner={"iamr_mode": mode}))
                checked = multibody[mode]
                write_pattern_outputs(pattern, folder)

            def sim_progress(done: float, total: float, i: int = i, label: str = label) -> None:
                report(i, 0.1 + 0.7 * done / max(total, 1e-12), f"{label}: simulating")

            result = _simulate(
                pattern,
                run_config,
                video_path=folder / "walk.mp4" if label in filmed else None,
                progress=sim_progress,
            )
            report(i, 0.8, f"{label}: writing")
            metrics[label] = _write_run(result, folder, {"multibody_zmp": checked})
            results[label] = result
            patterns.setdefault(mode, pattern)
        plot_torso_compare(results, stage / "torso_compare.png")
        plot_iamr_compare(patterns, stage / "iamr_compare.png")
        plot_step_traces(results, stage / "steps.png")
        write_json(stage / "metrics.json", metrics)
        (stage / "comparison.md").write_text(_comparison_md(metrics, config), encoding="utf-8")
        report(len(runs), 0.0, "done")
    return metrics


def _comparison_md(metrics: Mapping[str, Mapping[str, Any]], config: Config) -> str:
    gait = config.gait
    fell = [m for m, v in metrics.items() if v.get("fell")]
    lines = [
        "# Closed-loop comparison of IAMR modes",
        "",
        f"Straight walk of {gait.steps} steps, stride {gait.stride_m} m, single support "
        f"{gait.single_support_s} s, double support {gait.double_support_s} s, ZMP reference "
        f"({gait.zmp_x_m}, ±{gait.zmp_y_m}) m from the sole center; MuJoCo, 1 ms physics and "
        "control, position servos tracking the pattern's joint angles, simulation profile "
        f"'{config.simulation.profile}' (seed {config.simulation.seed}). The modes run with "
        f"stabilizer '{config.stabilizer.type}'; a '+dcm' column is the same plan with the "
        "DCM stabilizer (gains in its metrics.json). Everything but the IAMR mode and the "
        "stabilizer is equal.",
        "",
        format_table(metrics, markdown=True),
        "",
        "Peak-to-peak torso angles are taken from the start of the 2nd single support to "
        "the end of the second-to-last (or over what was walked before a fall). The ZMP "
        "ratios count single-support samples; 'on edge' means within 1 mm of the support "
        "polygon's edge, where the foot rotates about that edge.",
        "",
    ]
    if fell:
        lines += [f"**The robot fell in mode(s): {', '.join(fell)}.**", ""]
    lines += [
        "The `plan:` rows are the planned motion's own multibody ZMP (MuJoCo inverse "
        "dynamics of the joint pattern) against its reference in single support, the "
        "smallest margin of that ZMP inside both feet in double support, and how well the "
        "planner's IAMR correlates with the robot's true centroidal L̇ (n/a: the planner "
        "has none).",
        "",
        "Figures: `torso_compare.png`, `iamr_compare.png` (planner IAMR against the "
        "robot's L̇), `steps.png` (torso roll and lateral CoP over the steady steps), and "
        "per mode `<mode>/grf.png`, `torso.png`, `com.png`, `zmp.png`.",
        "",
    ]
    return "\n".join(lines)


def demo(
    out_dir: str | Path = "out/demo",
    steps: int = 10,
    progress: bool = True,
    robot: str = "mari3",
    stabilizer: str = "none",
    profile: str = "ideal",
    seed: int = 0,
) -> dict[str, Any]:
    """The paper's walk in the IAMR modes of :data:`COMPARE_MODES`, with a video of ``euler``.

    Writes everything :func:`compare` writes into ``out_dir``, with ``walk.mp4`` for
    mode ``euler``, and the ``multibody`` plan once more with the DCM stabilizer (column
    ``multibody+dcm``, unless ``stabilizer`` is already ``dcm``); shows a progress bar on
    stderr while it works. ``robot`` is the packaged robot (:mod:`ezr.robots`);
    ``stabilizer``, ``profile`` and ``seed`` as ``[stabilizer] type`` and
    ``[simulation]``.

    Returns:
        ``metrics`` (``{mode: metrics}``), ``table`` (:func:`format_table`),
        ``out_dir`` and ``wall_time_s``.
    """
    from ezr.errors import ConfigError

    if isinstance(steps, bool) or not isinstance(steps, int) or steps < 2:
        raise ConfigError(f"steps={steps!r} must be an integer >= 2")
    config = Config.for_robot(robot).replace(
        gait={"steps": steps},
        stabilizer={"type": stabilizer},
        simulation={"profile": profile, "seed": seed},
    )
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
                          progress=callback,
                          stabilized=() if stabilizer == "dcm" else ("multibody",))  # fmt: skip
    finally:
        if bar is not None:
            bar.close()
    return {
        "metrics": metrics,
        "table": format_table(metrics),
        "out_dir": str(out_dir),
        "wall_time_s": time.perf_counter() - start,
    }
