"""What each ``ezr`` sub-command does with its parsed arguments: call the library, print."""

from __future__ import annotations

import argparse
import dataclasses
import sys

from ezr.config_file import load_config
from ezr.errors import ConfigError, EzrError
from ezr.params import IAMR_MODES, Config
from ezr.robots import get_robot, robot_names


def loop_overrides(args: argparse.Namespace) -> dict[str, dict[str, object]]:
    """``[stabilizer]`` and ``[simulation]`` values given on the command line."""
    stabilizer = {} if args.stabilizer is None else {"type": args.stabilizer}
    simulation: dict[str, object] = {}
    if args.profile is not None:
        simulation["profile"] = args.profile
    if args.seed is not None:
        simulation["seed"] = args.seed
    return {"stabilizer": stabilizer, "simulation": simulation}


def _config(args: argparse.Namespace) -> Config:
    base = None if getattr(args, "robot", None) is None else get_robot(args.robot).config()
    config = load_config(args.config, base) if args.config is not None else (base or Config())
    if getattr(args, "robot", None) is not None and config.robot.name != args.robot:
        # --robot wins over a config file's [robot] name, with that robot's figures.
        config = dataclasses.replace(config, robot=get_robot(args.robot).params())
    gait = {}
    if getattr(args, "steps", None) is not None:
        gait["steps"] = args.steps
    planner = {}
    if getattr(args, "iamr", None) is not None:
        planner["iamr_mode"] = args.iamr
    footsteps = {}
    if getattr(args, "footsteps", None) is not None:
        footsteps = {"walk": "file", "file": str(args.footsteps)}
    config = config.replace(gait=gait, planner=planner, footsteps=footsteps)
    if config.footsteps.walk != "straight":
        from ezr.planning.footstep_plan import footstep_plan

        footstep_plan(config)  # a bad list or walk is refused before any work
    return config


def _warn_open_loop(config: Config) -> None:
    """One line on stderr when the run is open loop on a robot that cannot stand so."""
    from ezr.robots.registry import open_loop_note

    note = open_loop_note(config.robot.name, config.stabilizer.type)
    if note:
        print(f"ezr: {note} (--stabilizer dcm walks it)", file=sys.stderr)


def _warn_open_loop_pattern(args: argparse.Namespace) -> None:
    """:func:`_warn_open_loop` for ``ezr simulate --pattern``: its robot, the run's stabilizer."""
    from ezr.pattern import Pattern

    try:
        config = Pattern.load(args.pattern).config
    except (EzrError, OSError):  # an unreadable pattern: the simulation says why
        return
    if args.config is not None:
        config = dataclasses.replace(config, stabilizer=load_config(args.config).stabilizer)
    _warn_open_loop(config.replace(**loop_overrides(args)))


def cmd_plan(args: argparse.Namespace) -> None:
    """Ezr plan: the pattern with joints, its multibody check, its files and figures."""
    from ezr.report.outputs import PatternFiles, multibody_table, pattern_summary
    from ezr.report.plots import PLAN_LAYOUTS
    from ezr.report.side_by_side import FigureWorker

    config = _config(args)
    # The worker imports matplotlib and makes the figures ahead while this process plans
    # (not for --no-figures), then draws the plan while this one checks it; forked before
    # the planner's imports (numba), which it does not use.
    figures = not args.no_figures
    with (
        FigureWorker(warm=figures, layouts=PLAN_LAYOUTS) as worker,
        PatternFiles(args.out, worker, figures=figures) as files,
    ):
        from ezr.pipeline import plan_and_check
        from ezr.sim.feasibility import feasibility
        from ezr.warm import KernelsBeside

        modes = IAMR_MODES if args.all_modes else ()
        planned = KernelsBeside(worker).around_first_plan(config, files.planned)
        pattern, multibody = plan_and_check(config, modes, planned=planned)
        files.checked(pattern)  # the snapshots to the worker before the feasibility report
        report = feasibility(pattern)
        files.write_metrics({"iamr_mode": config.planner.iamr_mode, "multibody_zmp": multibody,
                             "feasibility": report.to_dict()})  # fmt: skip
    paths = files.paths
    print(pattern_summary(pattern))
    print(multibody_table(multibody))
    print(report.summary())
    print(f"  wrote {len(paths)} files to {args.out}: {', '.join(p.name for p in paths)}")


def cmd_simulate(args: argparse.Namespace) -> None:
    """Ezr simulate: play a saved pattern, or walk velocity commands, in MuJoCo."""
    from ezr.report.tables import format_table
    from ezr.workflows import simulate_commands, simulate_pattern_file

    if args.commands is not None:
        if args.viewer is not None:
            raise ConfigError(
                f"--viewer {args.viewer} works with --pattern only: a walk of velocity "
                "commands writes its replay (replay.html) instead"
            )
        config = _config(args).replace(**loop_overrides(args))
        if args.stabilizer is None and config.stabilizer.type == "none":
            config = config.replace(stabilizer={"type": "dcm"})
        metrics = simulate_commands(args.commands, args.out, config, video=not args.no_video,
                                    replay=not args.no_replay)  # fmt: skip
        print(format_table({metrics["iamr_mode"]: metrics}))
        tracking, cost = metrics["commands"], metrics["replan_ms"]
        print(
            f"  path {tracking['travelled_path_m']:.3f} m of {tracking['commanded_path_m']:.3f} m "
            f"commanded, heading {tracking['heading_final_deg']:.1f}° of "
            f"{tracking['commanded_turn_deg']:.1f}°; {cost['count']} replans, "
            f"{cost['mean'] or 0:.0f} ms mean, {cost['max'] or 0:.0f} ms max"
        )
        print(f"  wrote {args.out}")
        return
    _warn_open_loop_pattern(args)
    live = None
    if args.viewer == "web":
        from ezr.report.live import LiveView

        live = LiveView(args.host, args.port)
        print(f"ezr simulate: watch the walk at {live.url}", file=sys.stderr, flush=True)
    try:
        metrics = simulate_pattern_file(
            args.pattern, args.out, video=not args.no_video, replay=not args.no_replay,
            viewer=args.viewer == "mujoco", live=live,
            config=None if args.config is None else load_config(args.config),
            overrides=loop_overrides(args),
        )  # fmt: skip
        print(format_table({metrics["iamr_mode"]: metrics}))
        print(f"  wrote {args.out}")
        if live is not None:
            print(f"  its replay is at {live.url}replay; serving until Ctrl-C", flush=True)
            try:
                live.wait()
            except KeyboardInterrupt:
                pass
    finally:
        if live is not None:
            live.close()


def cmd_compare(args: argparse.Namespace) -> None:
    """Ezr compare: the same walk in several IAMR modes, simulated and tabled."""
    from ezr.report.tables import format_table
    from ezr.workflows import compare

    config = _config(args).replace(**loop_overrides(args))
    _warn_open_loop(config)
    metrics = compare(config, args.out, modes=args.modes, video=args.video,
                      replay=not args.no_replay)  # fmt: skip
    print(format_table(metrics))
    print(f"  wrote {args.out} (comparison.md, metrics.json, torso_compare.png, per-mode folders)")


def cmd_demo(args: argparse.Namespace) -> None:
    """Ezr demo: the paper's walk in the comparison's modes, with a video and ``+dcm``."""
    from ezr.workflows import demo

    result = demo(args.out, steps=args.steps, progress=not args.no_progress,
                  robot=args.robot or "mari3", stabilizer=args.stabilizer,
                  profile=args.profile or "ideal",
                  seed=0 if args.seed is None else args.seed,
                  footsteps=args.footsteps, replay=not args.no_replay)  # fmt: skip
    print(result["table"])
    if result["note"]:
        print(f"  {result['note']}")
    stabilized = ", multibody+dcm" if "multibody+dcm" in result["metrics"] else ""
    print(
        f"  wrote {result['out_dir']} in {result['wall_time_s']:.1f} s (comparison.md, "
        f"metrics.json, torso_compare.png, euler/walk.mp4, per-mode figures{stabilized})"
    )


def cmd_view(args: argparse.Namespace) -> None:
    """Ezr view: a walk's browser replay, one HTML file."""
    from ezr.report.replay import replay_run

    path = replay_run(args.run_dir, args.out, fps=args.fps)
    print(f"wrote {path} ({path.stat().st_size / 1e6:.1f} MB): open it in a browser")


def cmd_sweep(args: argparse.Namespace) -> None:
    """Ezr sweep: every walk of a sweep spec on Dask, one row per walk."""
    from ezr.sweep.run import run_sweep
    from ezr.sweep.spec import load_spec

    spec = load_spec(args.spec)
    outcome = run_sweep(spec, args.out, workers=args.workers, scheduler=args.scheduler,
                        progress=not args.no_progress, replays=args.replays)  # fmt: skip
    where = f" on {outcome.workers} workers" if outcome.ran else ""
    print(
        f"ezr sweep {spec.name}: {outcome.walks} walks, {outcome.skipped} already in "
        f"{args.out}, {outcome.ran} run{where} in {outcome.wall_s:.1f} s; {outcome.fell} fell, "
        f"{outcome.errors} could not be planned or simulated"
    )
    names = ", ".join(["results.parquet", "results.csv", *(p.name for p in outcome.report)])
    print(f"  wrote {args.out}: {names}")


def cmd_robots(args: argparse.Namespace) -> None:
    """Ezr robots: the packaged robots and their planner figures, or a robot's check."""
    if args.check:
        if args.name is None:
            raise ConfigError("ezr robots check needs a robot: " + ", ".join(robot_names()))
        from ezr.pipeline import plan_pattern
        from ezr.sim.feasibility import feasibility

        config = get_robot(args.name).config().replace(planner={"iamr_mode": "multibody"})
        report = feasibility(plan_pattern(config))
        print(report.summary())
        if report.problems:
            raise SystemExit(1)
        return
    for name in robot_names():
        robot = get_robot(name)
        figures = robot.params()
        inertia = figures.inertia
        print(f"{name}: {robot.title}")
        print(
            f"  mass {figures.mass_kg:.2f} kg, CoM height {figures.com_height_m:.4f} m, leg "
            f"{figures.leg_length_m:.3f} m, hip width {figures.hip_width_m:.3f} m, foot "
            f"{figures.foot_length_m:.3f} x {figures.foot_width_m:.3f} m"
        )
        print(
            f"  CoM inertia Ixx {inertia[0, 0]:.3f}, Iyy {inertia[1, 1]:.3f}, Izz "
            f"{inertia[2, 2]:.3f} kg m^2; {len(robot.joint_names)} joints; IK {robot.ik}; "
            f"model {robot.model_dir}/{robot.scene_file} ({robot.source})"
        )
