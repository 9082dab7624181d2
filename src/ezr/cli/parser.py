"""The ``ezr`` command line's arguments: one sub-command per job, each a declarative table."""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import NoReturn

from ezr._version import __version__
from ezr.cli.commands import (
    cmd_compare,
    cmd_demo,
    cmd_plan,
    cmd_robots,
    cmd_simulate,
    cmd_sweep,
    cmd_view,
)
from ezr.params import IAMR_MODES
from ezr.params.loop import PROFILES, STABILIZERS
from ezr.robots import robot_names
from ezr.workflows import COMPARE_MODES

__all__ = ["EXIT_ERROR", "build_parser"]

EXIT_ERROR = 2  # bad input: one line on stderr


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
    _add_footsteps_arg(p)


def _add_footsteps_arg(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--footsteps",
        type=Path,
        metavar="FILE",
        help="walk this footstep list (CSV or TOML, see docs: footsteps) instead of the "
        'config\'s walk: sets [footsteps] walk = "file", file = FILE',
    )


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


def _add_replay_arg(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--no-replay",
        action="store_true",
        help="skip the browser replay, replay.html (ezr view writes it later)",
    )


def _port(value: str) -> int:
    try:
        number = int(value)
    except ValueError:
        number = -1
    if not 0 <= number <= 65535:
        raise argparse.ArgumentTypeError(f"{value!r} is not a port number (0 to 65535)")
    return number


def _positive_float(value: str) -> float:
    try:
        number = float(value)
    except ValueError:
        number = math.nan
    if not (math.isfinite(number) and number > 0):
        raise argparse.ArgumentTypeError(f"{value!r} is not a positive number")
    return number


def build_parser() -> argparse.ArgumentParser:
    """The ``ezr`` argument parser (one sub-parser per command)."""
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
            "joints, snapshots, multibody_zmp .png; none with --no-figures) and prints a "
            "summary."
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
    p.add_argument(
        "--no-figures",
        action="store_true",
        help="write the data only (pattern.npz, pattern.csv, metrics.json): no figures or "
        "snapshots",
    )
    p.add_argument("--out", type=_out_dir, required=True, metavar="DIR", help="output folder")
    p.set_defaults(func=cmd_plan)

    p = sub.add_parser(
        "simulate",
        help="simulate a planned walk in MuJoCo and write measurements, figures and a video",
        description=(
            "Play a pattern written by `ezr plan` on the MARI-3-class model in MuJoCo: the "
            "robot starts at its stand posture on a flat floor and its position servos "
            "track the planned joint angles at 1 ms (no fixed base, no external forces), "
            "open loop or with the DCM stabilizer (--stabilizer dcm), on the ideal or a "
            "hardware-like robot (--profile). Or walk a velocity command schedule "
            "(--commands), planned from the config (--config, --robot) and replanned at every "
            "touch-down from the DCM stabilizer's estimate. Writes DIR/sim.npz, "
            "DIR/metrics.json, grf.png, torso.png, com.png, zmp.png, footsteps.png "
            "(stabilizer.png) and walk.mp4, and prints the metrics."
        ),
    )
    source = p.add_mutually_exclusive_group(required=True)
    source.add_argument("--pattern", type=Path, metavar="FILE.npz",
                        help="pattern.npz written by ezr plan")  # fmt: skip
    source.add_argument("--commands", type=Path, metavar="FILE.toml",
                        help="walk this velocity command schedule ([[segment]] vx_mps, vy_mps, "
                        "wz_radps, duration_s), replanned at every touch-down from the DCM "
                        "stabilizer's estimate (docs: footsteps)")  # fmt: skip
    p.add_argument("--out", type=_out_dir, required=True, metavar="DIR", help="output folder")
    p.add_argument("--no-video", action="store_true", help="skip the MP4 video")
    _add_replay_arg(p)
    p.add_argument("--config", type=Path, metavar="FILE.toml",
                   help="[stabilizer] and [simulation] from this file (default: the "
                   "pattern's own); with --commands, every parameter")  # fmt: skip
    _add_robot_arg(p, "mari3, with --commands")
    _add_loop_args(p)
    p.add_argument(
        "--viewer",
        nargs="?",
        const="mujoco",
        choices=("mujoco", "web"),
        help="mujoco (alone: --viewer): then replay the walk in MuJoCo's interactive viewer "
        "(needs a display); web: show the walk in a browser while it is simulated, at "
        "http://HOST:PORT/ (a remote machine: forward the port), in real time",
    )
    p.add_argument("--host", default="127.0.0.1",
                   help="--viewer web: the interface to serve on (default: 127.0.0.1; "
                   "0.0.0.0 for every one)")  # fmt: skip
    p.add_argument("--port", type=_port, default=8765,
                   help="--viewer web: the port to serve on (default: 8765)")  # fmt: skip
    p.set_defaults(func=cmd_simulate)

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
    _add_replay_arg(p)
    _add_loop_args(p)
    p.add_argument("--out", type=_out_dir, required=True, metavar="DIR", help="output folder")
    p.set_defaults(func=cmd_compare)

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
    _add_replay_arg(p)
    _add_robot_arg(p, "mari3")
    _add_footsteps_arg(p)
    _add_loop_args(p)
    p.set_defaults(func=cmd_demo)

    p = sub.add_parser(
        "view",
        help="write a walk's replay: one HTML file that opens in a browser from disk",
        description=(
            "Write the browser replay of a simulated walk: one self-contained HTML file "
            "(no server, no network) with the robot in 3-D as simulated and its plan as a "
            "ghost, the support polygon, planned and measured ZMP, CoM, DCM, footsteps and "
            "contact forces, play/pause, speed and a time slider linked to plots of the "
            "torso angles, ZMP and forces. RUN_DIR is a folder written by ezr simulate or "
            "one mode's folder of ezr compare / ezr demo (they write replay.html "
            "themselves unless --no-replay)."
        ),
    )
    p.add_argument("run_dir", type=Path, metavar="RUN_DIR", help="the walk's folder (sim.npz)")
    p.add_argument("--out", type=Path, metavar="FILE.html",
                   help="the file to write (default: RUN_DIR/replay.html)")  # fmt: skip
    p.add_argument("--fps", type=_positive_float, default=50.0, metavar="N",
                   help="frames per second of walk (default: 50; every tip and the fall "
                   "are kept besides)")  # fmt: skip
    p.set_defaults(func=cmd_view)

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
    p.add_argument("--replays", action="store_true",
                   help="also write each walk's browser replay, DIR/replays/<id>.html, linked "
                   "from summary.md (a finished walk without one runs again)")  # fmt: skip
    p.set_defaults(func=cmd_sweep)

    p = sub.add_parser(
        "robots",
        help="list the packaged robots and their planner figures; check one's default walk",
        description=(
            "List the packaged robots (--robot NAME, [robot] name in a config) with the "
            "planner's figures at their standing posture, as stored beside each model. "
            "`ezr robots check NAME` plans the robot's default walk (multibody) and prints "
            "its feasibility report: joint ranges, speeds, the torques the motion needs "
            "against the actuators' limits and the ankles' ZMP room, before any simulation; "
            "it exits with status 1 when the plan is past a limit."
        ),
    )
    p.add_argument("check", nargs="?", choices=["check"], help="check a robot's default walk")
    p.add_argument("name", nargs="?", choices=robot_names(), help="the robot to check")
    p.set_defaults(func=cmd_robots)
    return parser
