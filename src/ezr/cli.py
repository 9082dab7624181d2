"""Command-line interface: ``ezr plan``, ``simulate``, ``compare``, ``demo``, ``sweep``, ``robots``.

A thin layer: it parses arguments, calls the library and prints. Any
:class:`~ezr.errors.EzrError` becomes one line on stderr and exit status 2.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import signal
import sys
import threading
from collections.abc import Sequence
from pathlib import Path
from types import FrameType
from typing import NoReturn

from ezr import robots
from ezr._version import __version__
from ezr.config_file import load_config
from ezr.control.params import PROFILES, STABILIZERS
from ezr.errors import EzrError
from ezr.io import Aborted, abort_requested, check_out_dir, clear_abort, request_abort
from ezr.params import IAMR_MODES, Config
from ezr.robots import robot_names
from ezr.workflows import COMPARE_MODES

__all__ = ["main"]

EXIT_ERROR = 2


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:
        self.exit(EXIT_ERROR, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def _positive_int(value: str) -> int:
    try:
        number = int(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{value!r} is not an integer") from None
    if number < 1:
        raise argparse.ArgumentTypeError(f"{value!r} must be >= 1")
    return number


def _out_dir(value: str) -> Path:
    """``--out``: a folder path; the empty string is not the current folder."""
    if not value.strip():
        raise argparse.ArgumentTypeError("'' is empty: give the output folder")
    return Path(value)


def _add_config_args(p: argparse.ArgumentParser, steps_default: str = "from the config") -> None:
    p.add_argument(
        "--config",
        type=Path,
        metavar="FILE.toml",
        help="TOML parameter file (see examples/paper.toml); default: built-in paper setting",
    )
    p.add_argument(
        "--steps", type=int, metavar="N", help=f"number of steps (default: {steps_default})"
    )
    _add_robot_arg(p, "from the config, else mari3")


def _add_robot_arg(p: argparse.ArgumentParser, default: str) -> None:
    p.add_argument(
        "--robot",
        choices=robot_names(),
        help=f"packaged robot (see `ezr robots`; default: {default}); its figures replace the "
        "config's [robot] figures",
    )


def _add_loop_args(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--stabilizer",
        choices=STABILIZERS,
        help="feedback from the robot's sensors: none (open loop, the paper's; default) or "
        "dcm (DCM stabilizer, online IK, foot damping; gains in [stabilizer])",
    )
    p.add_argument(
        "--profile",
        choices=PROFILES,
        help="simulated robot: ideal (as planned; default) or hardware (softer servos, "
        "friction, sensor delay and noise, mass/CoM errors, softer feet)",
    )
    p.add_argument(
        "--seed", type=int, metavar="N", help="seed of the hardware profile's draws (default 0)"
    )


def _loop_overrides(args: argparse.Namespace) -> dict[str, dict[str, object]]:
    """``[stabilizer]`` and ``[simulation]`` values given on the command line."""
    stabilizer = {} if args.stabilizer is None else {"type": args.stabilizer}
    simulation: dict[str, object] = {}
    if args.profile is not None:
        simulation["profile"] = args.profile
    if args.seed is not None:
        simulation["seed"] = args.seed
    return {"stabilizer": stabilizer, "simulation": simulation}


def _build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="ezr",
        description=(
            "Biped walking patterns by Eulerian ZMP Resolution (Ugurlu & Kawamura, ICRA 2010): "
            "plan a walk, turn it into joint motion for a MARI-3-class biped and check it "
            "in a MuJoCo simulation."
        ),
    )
    parser.add_argument("--version", action="version", version=f"ezr {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True

    p = sub.add_parser(
        "plan",
        help="plan a walk and write pattern.npz, pattern.csv and figures",
        description=(
            "Plan a straight walk from standing to standing: CoM, ZMP reference, feet and "
            "support phases sampled at the control period; the joint motion of the "
            "MARI-3-class model by CoM-based inverse kinematics; and the ZMP of the whole "
            "multibody motion (MuJoCo inverse dynamics) against the reference, for the "
            "plan's IAMR mode (every mode with --all-modes). Writes DIR/pattern.npz, "
            "DIR/pattern.csv, DIR/metrics.json and figures (pattern_xy, pattern_time, "
            "joints, snapshots, multibody_zmp .png) and prints a summary."
        ),
    )
    _add_config_args(p)
    p.add_argument(
        "--iamr",
        choices=IAMR_MODES,
        help="IAMR mode: euler (paper, default), euler_inertia_rate, zero (3-D LIPM), "
        "multibody (the whole robot's L̇, iterated to consistency)",
    )
    p.add_argument(
        "--all-modes",
        action="store_true",
        help="also plan and check the same walk in every other IAMR mode (the table)",
    )
    p.add_argument("--out", type=_out_dir, required=True, metavar="DIR", help="output folder")
    p.set_defaults(func=_cmd_plan)

    p = sub.add_parser(
        "simulate",
        help="simulate a planned walk in MuJoCo and write measurements, figures and a video",
        description=(
            "Play a pattern written by `ezr plan` on the MARI-3-class model in MuJoCo: the "
            "robot starts at its stand posture on a flat floor and its position servos "
            "track the planned joint angles at 1 ms (no fixed base, no external forces), "
            "open loop or with the DCM stabilizer (--stabilizer dcm), on the ideal or a "
            "hardware-like robot (--profile). Writes DIR/sim.npz, DIR/metrics.json, grf.png, "
            "torso.png, com.png, zmp.png (stabilizer.png) and walk.mp4, and prints the metrics."
        ),
    )
    p.add_argument("--pattern", type=Path, required=True, metavar="FILE.npz",
                   help="pattern.npz written by ezr plan")  # fmt: skip
    p.add_argument("--out", type=_out_dir, required=True, metavar="DIR", help="output folder")
    p.add_argument("--no-video", action="store_true", help="skip the MP4 video")
    p.add_argument("--config", type=Path, metavar="FILE.toml",
                   help="[stabilizer] and [simulation] from this file (default: the "
                   "pattern's own)")  # fmt: skip
    _add_loop_args(p)
    p.add_argument(
        "--viewer",
        action="store_true",
        help="then replay the walk in MuJoCo's interactive viewer (needs a display)",
    )
    p.set_defaults(func=_cmd_simulate)

    p = sub.add_parser(
        "compare",
        help="plan and simulate the same walk with and without the IAMR terms",
        description=(
            "Plan and simulate the same walk in several IAMR modes, everything else equal "
            "(the paper's central comparison: 'euler' against 'zero', and 'multibody', the "
            "plan that is consistent with the whole robot). Writes DIR/<mode>/ "
            "(pattern, simulation, figures), DIR/torso_compare.png (the paper's Fig. 6 "
            "overlay), DIR/comparison.md and DIR/metrics.json, and prints a table."
        ),
    )
    _add_config_args(p)
    p.add_argument("--modes", nargs="+", choices=IAMR_MODES, default=list(COMPARE_MODES),
                   metavar="MODE",
                   help=f"IAMR modes to compare (default: {' '.join(COMPARE_MODES)})")  # fmt: skip
    p.add_argument("--video", action="store_true", help="also write a video of every mode")
    _add_loop_args(p)
    p.add_argument("--out", type=_out_dir, required=True, metavar="DIR", help="output folder")
    p.set_defaults(func=_cmd_compare)

    p = sub.add_parser(
        "demo",
        help="the paper's walk in three IAMR modes, simulated, with figures and a video",
        description=(
            "The main job on the built-in defaults (the paper's setting): plan, simulate and "
            "compare the walk with the paper's IAMR terms ('euler'), without them ('zero') "
            "and with the whole robot's ('multibody'), with a video of the paper's mode. "
            "Writes everything into --out and prints a summary table."
        ),
    )
    p.add_argument(
        "--steps", type=int, default=10, metavar="N", help="number of steps (default: 10)"
    )
    p.add_argument("--out", type=_out_dir, default=Path("out/demo"), metavar="DIR",
                   help="output folder (default: out/demo)")  # fmt: skip
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    _add_robot_arg(p, "mari3")
    _add_loop_args(p)
    p.set_defaults(func=_cmd_demo)

    p = sub.add_parser(
        "sweep",
        help="many walks over a grid of parameters (gait envelope, robustness), on Dask",
        description=(
            "Plan, simulate and measure every walk of a sweep spec (axes over any config key "
            "or perturbation, IAMR modes, robots, stabilizers, profiles; see "
            "examples/envelope.toml and examples/robustness.toml), one Dask task per walk, on "
            "an embedded LocalCluster (--workers) or a running cluster (--scheduler). "
            "Writes DIR/results.parquet, DIR/results.csv (one row per walk, a walk that "
            "cannot be planned is a row with its error), DIR/summary.md, a heat map or line "
            "figure per study and DIR/walks.jsonl (every finished walk: a rerun skips them)."
        ),
    )
    p.add_argument("--spec", type=Path, required=True, metavar="SWEEP.toml",
                   help="the sweep spec")  # fmt: skip
    p.add_argument("--out", type=_out_dir, required=True, metavar="DIR",
                   help="the sweep's folder (a rerun runs only the walks not in it)")  # fmt: skip
    where = p.add_mutually_exclusive_group()
    where.add_argument("--workers", type=_positive_int, metavar="N",
                       help="worker processes of the embedded LocalCluster (default: one "
                       "per CPU)")  # fmt: skip
    where.add_argument("--scheduler", metavar="ADDRESS",
                       help="a running Dask scheduler, e.g. tcp://host:8786, whose workers "
                       "have ezr installed")  # fmt: skip
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=_cmd_sweep)

    p = sub.add_parser(
        "robots",
        help="list the packaged robots and their planner figures",
        description=(
            "List the packaged robots (--robot NAME, [robot] name in a config) with the "
            "planner's figures at their standing posture, as stored beside each model."
        ),
    )
    p.set_defaults(func=_cmd_robots)
    return parser


def _config(args: argparse.Namespace) -> Config:
    base = None if getattr(args, "robot", None) is None else robots.config(args.robot)
    config = load_config(args.config, base) if args.config is not None else (base or Config())
    if getattr(args, "robot", None) is not None and config.robot.name != args.robot:
        # --robot wins over a config file's [robot] name, with that robot's figures.
        config = dataclasses.replace(config, robot=robots.get_robot(args.robot).params())
    gait = {}
    if getattr(args, "steps", None) is not None:
        gait["steps"] = args.steps
    planner = {}
    if getattr(args, "iamr", None) is not None:
        planner["iamr_mode"] = args.iamr
    return config.replace(gait=gait, planner=planner)


def _cmd_plan(args: argparse.Namespace) -> None:
    from ezr.pipeline import plan_and_check
    from ezr.report.outputs import multibody_table, pattern_summary, write_pattern_outputs

    config = _config(args)
    pattern, multibody = plan_and_check(config, IAMR_MODES if args.all_modes else ())
    metrics = {"iamr_mode": config.planner.iamr_mode, "multibody_zmp": multibody}
    paths = write_pattern_outputs(pattern, args.out, metrics)
    print(pattern_summary(pattern))
    print(multibody_table(multibody))
    print(f"  wrote {len(paths)} files to {args.out}: {', '.join(p.name for p in paths)}")


def _cmd_simulate(args: argparse.Namespace) -> None:
    from ezr.report.tables import format_table
    from ezr.workflows import simulate_pattern_file

    metrics = simulate_pattern_file(
        args.pattern, args.out, video=not args.no_video, viewer=args.viewer,
        config=None if args.config is None else load_config(args.config),
        overrides=_loop_overrides(args),
    )  # fmt: skip
    print(format_table({metrics["iamr_mode"]: metrics}))
    print(f"  wrote {args.out}")


def _cmd_compare(args: argparse.Namespace) -> None:
    from ezr.report.tables import format_table
    from ezr.workflows import compare

    config = _config(args).replace(**_loop_overrides(args))
    metrics = compare(config, args.out, modes=args.modes, video=args.video)
    print(format_table(metrics))
    print(f"  wrote {args.out} (comparison.md, metrics.json, torso_compare.png, per-mode folders)")


def _cmd_demo(args: argparse.Namespace) -> None:
    from ezr.workflows import demo

    result = demo(args.out, steps=args.steps, progress=not args.no_progress,
                  robot=args.robot or "mari3", stabilizer=args.stabilizer or "none",
                  profile=args.profile or "ideal",
                  seed=0 if args.seed is None else args.seed)  # fmt: skip
    print(result["table"])
    print(
        f"  wrote {result['out_dir']} in {result['wall_time_s']:.1f} s (comparison.md, "
        "metrics.json, torso_compare.png, euler/walk.mp4, per-mode figures, multibody+dcm)"
    )


def _cmd_sweep(args: argparse.Namespace) -> None:
    from ezr.sweep.run import run_sweep
    from ezr.sweep.spec import load_spec

    spec = load_spec(args.spec)
    outcome = run_sweep(spec, args.out, workers=args.workers, scheduler=args.scheduler,
                        progress=not args.no_progress)  # fmt: skip
    where = f" on {outcome.workers} workers" if outcome.ran else ""
    print(
        f"ezr sweep {spec.name}: {outcome.walks} walks, {outcome.skipped} already in "
        f"{args.out}, {outcome.ran} run{where} in {outcome.wall_s:.1f} s; {outcome.fell} fell, "
        f"{outcome.errors} could not be planned or simulated"
    )
    print(f"  wrote {args.out}: results.parquet, results.csv, summary.md, figures")


class _Terminated(Exception):
    """SIGTERM, raised where the process is so that every cleanup runs."""


def _in_compiler(frame: FrameType | None) -> bool:
    """Whether the interrupted code is numba's compiler or llvmlite (its ctypes callbacks)."""
    while frame is not None:
        name = frame.f_code.co_filename
        if (
            "llvmlite" in name
            or f"{os.sep}numba{os.sep}" in name
            or f"{os.sep}ctypes{os.sep}" in name
        ):
            return True
        frame = frame.f_back
    return False


def _on_sigterm(signum: int, frame: FrameType | None) -> None:
    request_abort()  # holds even if the exception below is swallowed somewhere
    if _in_compiler(frame):
        # An exception raised inside an llvmlite callback is lost and leaves the compiler
        # broken (a crash, not a clean exit): ask again once it is out of there.
        threading.Timer(0.05, os.kill, (os.getpid(), signal.SIGTERM)).start()
        return
    raise _Terminated


def _cmd_robots(args: argparse.Namespace) -> None:
    for name in robot_names():
        robot = robots.get_robot(name)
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


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``ezr`` command line; return the exit status."""
    # Offscreen rendering needs an OpenGL platform chosen before MuJoCo is imported;
    # EGL renders on the CPU without a display.
    os.environ.setdefault("MUJOCO_GL", "egl")
    parser = _build_parser()
    args = parser.parse_args(argv)
    previous = signal.getsignal(signal.SIGTERM)
    in_main_thread = threading.current_thread() is threading.main_thread()
    if in_main_thread:
        signal.signal(signal.SIGTERM, _on_sigterm)
    clear_abort()
    try:
        if getattr(args, "out", None) is not None:
            check_out_dir(args.out)  # before any work
        args.func(args)
        if abort_requested():
            raise _Terminated
    except Aborted:
        print(f"ezr {args.command}: terminated", file=sys.stderr)
        return 143
    except EzrError as exc:
        print(f"ezr {args.command}: error: {exc}", file=sys.stderr)
        return EXIT_ERROR
    except OSError as exc:
        print(f"ezr {args.command}: error: {exc}", file=sys.stderr)
        return EXIT_ERROR
    except KeyboardInterrupt:
        print(f"ezr {args.command}: interrupted", file=sys.stderr)
        return 130
    except _Terminated:
        print(f"ezr {args.command}: terminated", file=sys.stderr)
        return 143
    except SystemError as exc:
        # A signal that arrives inside compiled (numba) code surfaces as a SystemError
        # whose context is the handler's exception.
        cause = exc.__cause__ or exc.__context__
        if isinstance(cause, _Terminated | Aborted):
            print(f"ezr {args.command}: terminated", file=sys.stderr)
            return 143
        if isinstance(cause, KeyboardInterrupt):
            print(f"ezr {args.command}: interrupted", file=sys.stderr)
            return 130
        raise
    finally:
        if in_main_thread:
            signal.signal(signal.SIGTERM, previous)
    return 0


if __name__ == "__main__":
    sys.exit(main())
