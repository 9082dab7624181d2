"""Command-line interface: ``ezr plan``, ``ezr simulate``, ``ezr compare``, ``ezr demo``.

A thin layer: it parses arguments, calls the library and prints. Any
:class:`~ezr.errors.EzrError` becomes one line on stderr and exit status 2.
"""

from __future__ import annotations

import argparse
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
            "support phases sampled at the control period. Writes DIR/pattern.npz, "
            "DIR/pattern.csv, DIR/pattern_xy.png and DIR/pattern_time.png and prints a "
            "summary."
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
    from ezr.planner import plan
    from ezr.report import pattern_summary, write_pattern_outputs

    config = _config(args)
    pattern = plan(config)
    paths = write_pattern_outputs(pattern, args.out)
    print(pattern_summary(pattern))
    for path in paths:
        print(f"  wrote {path}")


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``ezr`` command line; return the exit status."""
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
