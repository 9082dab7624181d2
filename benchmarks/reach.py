"""Stride reach by CoM height: the longest stride each IAMR mode can plan with IK.

Run: ``.venv/bin/python benchmarks/reach.py [HEIGHT_M ...]``. For each constant CoM
height (``[robot] com_height_m``; the default is the model's ``stand`` keyframe) and the
paper's timing (0.4/0.2 s, 4 steps), it raises the stride in 1 cm steps from 0.10 m
until the plan or its CoM-based IK fails, and prints the longest stride that works and
why the next one does not.
"""

from __future__ import annotations

import re
import sys

import numpy as np

from ezr.errors import EzrError
from ezr.params import Config
from ezr.pipeline import plan_pattern
from ezr.provenance import print_provenance
from ezr.robots.model import load_model

MODES = ("euler", "zero", "multibody")


def longest(model, height: float, mode: str) -> tuple[float | None, str]:
    best, why = None, ""
    for stride in np.round(np.arange(0.10, 0.40, 0.01), 2):
        config = Config().replace(
            robot={"com_height_m": height},
            gait={"steps": 4, "stride_m": float(stride)},
            planner={"iamr_mode": mode},
        )
        try:
            plan_pattern(config, model=model)
        except EzrError as exc:
            why = f"{_reason(str(exc))} at {stride:.2f} m"
            break
        best = float(stride)
    return best, why


def _reason(message: str) -> str:
    """What stopped a stride, in two words: the leg's reach or the joint past its range."""
    if "out of the legs' reach" in message:
        return "knee straight"
    joint = re.match(r"joint (\S+) reaches", message)
    return f"{joint.group(1)} range" if joint else message[:40]


def main() -> None:
    print_provenance()
    model = load_model()
    default = Config().robot.com_height_m
    heights = [float(h) for h in sys.argv[1:]] or [0.5747, default, 0.54, 0.52]
    print(f"{'CoM height [m]':>15}" + "".join(f"{m:>40}" for m in MODES))
    for h in heights:
        cells = []
        for mode in MODES:
            best, why = longest(model, h, mode)
            cells.append(f"{best if best is not None else '-':>6} ({why})")
        tag = " (default)" if abs(h - default) < 1e-9 else ""
        print(f"{h:>15.4f}" + "".join(f"{c:>40}" for c in cells) + tag)


if __name__ == "__main__":
    main()
