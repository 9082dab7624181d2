"""Size and writing time of the browser replay of a 10-step walk, per robot.

Run: ``MUJOCO_GL=egl .venv/bin/python benchmarks/bench_replay.py [--robots g1]``. For each
robot, its
default 10-step walk (``multibody`` plan, ``dcm`` stabilizer, ideal profile) is planned
and simulated once; then :func:`ezr.report.replay.write_replay` writes its replay (the plan
as the ghost) three times: the first write includes loading the robot's model and reading
the JavaScript libraries, the best of the others is a write in a process that has done
one. Targets: at most 20 MB and 10 s for a 10-step walk.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import ezr.walk as walk
from ezr.provenance import print_provenance
from ezr.report.replay import write_replay
from ezr.robots import get_robot

ROBOTS = ("mari3", "g1", "talos", "romeo")
STEPS = 10
WRITES = 3


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robots", nargs="+", choices=ROBOTS, default=list(ROBOTS))
    args = parser.parse_args()
    print_provenance()
    print(f"{'robot':<8}{'walk s':>8}{'frames':>8}{'first write s':>15}{'write s':>9}{'MB':>7}")
    for name in args.robots:
        config = (
            get_robot(name)
            .config()
            .replace(
                gait={"steps": STEPS},
                planner={"iamr_mode": "multibody"},
                stabilizer={"type": "dcm"},
            )
        )
        done = walk.run(config)
        times = []
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / "replay.html"
            for _ in range(WRITES):
                start = time.perf_counter()
                write_replay(done.result, path, pattern=done.pattern)
                times.append(time.perf_counter() - start)
            size = path.stat().st_size / 1e6
            text = path.read_text(encoding="utf-8")
        frames = text.split('"count":', 1)[1].split(",", 1)[0]
        print(
            f"{name:<8}{done.result.t[-1]:8.2f}{frames:>8}{times[0]:15.2f}{min(times[1:]):9.2f}"
            f"{size:7.1f}"
        )


if __name__ == "__main__":
    main()
