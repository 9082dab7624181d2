"""Command-line interface: ``ezr plan``, ``ezr simulate``, ``ezr compare``, ``ezr demo``.

A thin layer: it parses arguments, calls the library and prints. Any
:class:`~ezr.errors.EzrError` becomes one line on stderr and exit status 2.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import NoReturn

from ezr import __version__
from ezr.errors import EzrError
from ezr.params import IAMR_MODES, Config, load_config

__all__ = ["main"]

EXIT_ERROR = 2


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:
        self.exit(EXIT_ERROR, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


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
            "multibody motion (MuJoCo inverse dynamics) against the reference, for every "
            "IAMR mode. Writes DIR/pattern.npz, DIR/pattern.csv, DIR/metrics.json and "
            "figures (pattern_xy, pattern_time, joints, snapshots, multibody_zmp .png) and "
            "prints a summary."
        ),
    )
    _add_config_args(p)
    p.add_argument(
        "--iamr",
        choices=IAMR_MODES,
        help="IAMR mode: euler (paper, default), euler_inertia_rate, zero (3-D LIPM)",
    )
    p.add_argument("--out", type=Path, required=True, metavar="DIR", help="output folder")
    p.set_defaults(func=_cmd_plan)
    return parser


def _config(args: argparse.Namespace) -> Config:
    config = load_config(args.config) if args.config is not None else Config()
    gait = {}
    if getattr(args, "steps", None) is not None:
        gait["steps"] = args.steps
    planner = {}
    if getattr(args, "iamr", None) is not None:
        planner["iamr_mode"] = args.iamr
    return config.replace(gait=gait, planner=planner)


def _cmd_plan(args: argparse.Namespace) -> None:
    from ezr.pipeline import plan_and_check
    from ezr.report import multibody_table, pattern_summary, write_pattern_outputs

    config = _config(args)
    pattern, multibody = plan_and_check(config)
    metrics = {"iamr_mode": config.planner.iamr_mode, "multibody_zmp": multibody}
    paths = write_pattern_outputs(pattern, args.out, metrics)
    print(pattern_summary(pattern))
    print(multibody_table(multibody))
    print(f"  wrote {len(paths)} files to {args.out}: {', '.join(p.name for p in paths)}")


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``ezr`` command line; return the exit status."""
    # Offscreen rendering needs an OpenGL platform chosen before MuJoCo is imported;
    # EGL renders on the CPU without a display.
    os.environ.setdefault("MUJOCO_GL", "egl")
    parser = _build_parser()
    args = parser.parse_args(argv)
    try:
        args.func(args)
    except EzrError as exc:
        print(f"ezr {args.command}: error: {exc}", file=sys.stderr)
        return EXIT_ERROR
    except OSError as exc:
        print(f"ezr {args.command}: error: {exc}", file=sys.stderr)
        return EXIT_ERROR
    except KeyboardInterrupt:
        print(f"ezr {args.command}: interrupted", file=sys.stderr)
        return 130
    return 0


if __name__ == "__main__":
    sys.exit(main())
