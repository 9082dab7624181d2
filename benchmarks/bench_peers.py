"""ezr against placo, side by side: the same walk planned by both, per 1 ms sample.

Run: ``.venv/bin/python benchmarks/bench_peers.py [--reps 7]``. placo (0.10.2) is not a
dependency of ezr: the benchmark installs it into its own environment,
``build/peers/placo`` (once; it needs the package index), and runs it there as a
persistent worker (``benchmarks/peers/placo_worker.py``); ezr runs as another persistent
worker in this environment. Requests alternate between the two, imports and each
worker's first call excluded; each figure is the best of ``--reps``.

The walk: the Unitree G1's default gait (ezr's, MARI-3's scaled to the G1), 20 straight
steps, on the same URDF (``g1_29dof_rev_1_0.urdf`` with placo's ``left_foot``,
``right_foot`` and ``trunk`` frames added at ezr's sole centers and its pelvis). The
problems compared:

- **pattern**: ezr's plan in an IAMR mode (``euler``: the paper's EZR; ``zero``: the
  LIPM) at 1 ms, against placo's walk pattern generator (its LIPM QP over the whole walk
  on its coarsest usable grid, ``single_support_timesteps`` for dt ≈ 40 ms) sampled at
  1 ms (CoM position, velocity, acceleration, ZMP and both feet per sample);
- **with joints**: ezr's ``multibody`` plan (the iteration of plan, leg IK and
  centroidal L̇ until the robot's own ZMP is the reference) against placo's walk loop,
  its kinematics solver one step per 1 ms tick (``WalkTasks`` from the trajectory).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import re
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

from ezr.provenance import print_provenance

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
PLACO_ENV = ROOT / "build" / "peers" / "placo"
PLACO_VERSION = "0.10.2"
#: placo's frames, at ezr's G1 sole centers (in the ankle-roll links) and its pelvis.
PLACO_FRAMES = """
<link name="left_foot"/><joint name="left_foot_fixed" type="fixed">
<parent link="left_ankle_roll_link"/><child link="left_foot"/><origin xyz="0.035 0 -0.035"/>
</joint>
<link name="right_foot"/><joint name="right_foot_fixed" type="fixed">
<parent link="right_ankle_roll_link"/><child link="right_foot"/><origin xyz="0.035 0 -0.035"/>
</joint>
<link name="trunk"/><joint name="trunk_fixed" type="fixed">
<parent link="pelvis"/><child link="trunk"/></joint>
"""
#: ezr's IAMR mode for each compared problem.
PROBLEMS = (("pattern", "euler"), ("pattern", "zero"), ("kinematics", "multibody"))


def _placo_python() -> Path:
    """placo's environment's interpreter, the environment made on first use."""
    python = PLACO_ENV / "bin" / "python"
    if not python.exists():
        print(f"# installing placo {PLACO_VERSION} into {PLACO_ENV} (once)", flush=True)
        subprocess.run([sys.executable, "-m", "venv", str(PLACO_ENV)], check=True)
        subprocess.run([str(python), "-m", "pip", "install", "--quiet",
                        f"placo=={PLACO_VERSION}"], check=True)  # fmt: skip
    return python


def _placo_urdf() -> Path:
    """The G1's URDF with placo's frames, without meshes (neither side draws)."""
    from ezr.robots.urdf import URDF_FILES, example_robot_data

    text = (example_robot_data() / URDF_FILES["g1"]).read_text(encoding="utf-8")
    text = re.sub(r"<(visual|collision)>.*?</\1>", "", text, flags=re.S)
    path = PLACO_ENV.parent / "g1_placo.urdf"
    path.write_text(text.replace("</robot>", PLACO_FRAMES + "</robot>"), encoding="utf-8")
    return path


def _gait(steps: int) -> dict[str, Any]:
    from ezr import robots

    config = robots.config("g1")
    gait = dataclasses.asdict(config.gait) | {"steps": steps}
    return gait | {
        "com_height_m": config.robot.com_height_m,
        "foot_length_m": config.robot.foot_length_m,
        "foot_width_m": config.robot.foot_width_m,
    }


def ezr_worker() -> None:
    """ezr's side: one JSON request per stdin line, one JSON answer per stdout line."""
    from ezr import robots
    from ezr.pipeline import plan

    for line in sys.stdin:
        request = json.loads(line)
        config = robots.config("g1").replace(
            gait={"steps": request["gait"]["steps"]}, planner={"iamr_mode": request["mode"]}
        )
        start = time.perf_counter()
        pattern = plan(config)
        seconds = time.perf_counter() - start
        print(json.dumps({"seconds": seconds, "samples": len(pattern)}), flush=True)


class _Worker:
    def __init__(self, argv: list[str]) -> None:
        self.proc = subprocess.Popen(argv, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                     stderr=subprocess.DEVNULL, text=True)  # fmt: skip

    def ask(self, request: dict[str, Any]) -> dict[str, Any]:
        assert self.proc.stdin is not None and self.proc.stdout is not None
        self.proc.stdin.write(json.dumps(request) + "\n")
        self.proc.stdin.flush()
        answer = self.proc.stdout.readline()
        if not answer:
            raise RuntimeError(f"worker {self.proc.args} ended without answering")
        result: dict[str, Any] = json.loads(answer)
        return result

    def close(self) -> None:
        assert self.proc.stdin is not None
        self.proc.stdin.close()
        self.proc.wait(timeout=60)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--reps", type=int, default=7)
    parser.add_argument("--steps", type=int, default=20)
    parser.add_argument("--worker", choices=["ezr"], help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker == "ezr":
        ezr_worker()
        return
    print_provenance()
    placo = _Worker([str(_placo_python()), str(HERE / "peers" / "placo_worker.py")])
    ours = _Worker([sys.executable, __file__, "--worker", "ezr"])
    gait, urdf = _gait(args.steps), str(_placo_urdf())
    print(f"G1, {args.steps} straight steps of its default gait; best of {args.reps} "
          "after a first call, requests alternated\n")  # fmt: skip
    print("| problem | ezr | µs/sample | placo | µs/sample | ratio |")
    print("|---|---|---|---|---|---|")
    try:
        for task, mode in PROBLEMS:
            best = {"ezr": float("inf"), "placo": float("inf")}
            samples = {}
            for rep in range(args.reps + 1):
                for name, worker, request in (
                    ("ezr", ours, {"mode": mode, "gait": gait}),
                    ("placo", placo, {"task": task, "gait": gait, "urdf": urdf}),
                ):
                    answer = worker.ask(request)
                    samples[name] = answer["samples"]
                    if rep > 0:  # the first call loads caches
                        best[name] = min(best[name], answer["seconds"] / answer["samples"])
            ezr_us, placo_us = 1e6 * best["ezr"], 1e6 * best["placo"]
            theirs = "LIPM QP, 40 ms grid" if task == "pattern" else "walk loop + IK"
            print(f"| {task} | `{mode}` ({samples['ezr']} samples) | {ezr_us:.2f} | "
                  f"{theirs} ({samples['placo']} samples) | {placo_us:.2f} | "
                  f"{placo_us / ezr_us:.1f}× |", flush=True)  # fmt: skip
    finally:
        placo.close()
        ours.close()


if __name__ == "__main__":
    main()
