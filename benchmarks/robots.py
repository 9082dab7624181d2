"""Each packaged robot's default walk: 10 `multibody` steps, planned and played open loop.

Run: ``.venv/bin/python benchmarks/robots.py [--steps 10] [--modes multibody euler]
[--robots g1 talos]`` (every packaged robot by default).
The gait is MARI-3's default scaled to each robot (:func:`ezr.params.scaled_gait`); the
table is the one on the documentation's robots page. Each walk goes through
:mod:`ezr.walk`; "model load" is the robot's models (assembled once per process), "plan
time" the plan with its joints and multibody check.
"""

from __future__ import annotations

import argparse
import os
import time

from ezr import robots, walk
from ezr.provenance import print_provenance
from ezr.robots import robot_names


def main() -> None:
    print_provenance()
    os.environ.setdefault("MUJOCO_GL", "egl")
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=10)
    parser.add_argument("--modes", nargs="+", default=["multibody"])
    parser.add_argument("--robots", nargs="+", choices=robot_names(), default=list(robot_names()))
    args = parser.parse_args()
    header = ("| robot | mode | gait | fell | distance | steady speed | Froude | ZMP inside | "
              "on edge | roll p-p | pitch p-p | foot tilt | plan ZMP RMS x/y | model load | "
              "plan time |")  # fmt: skip
    print(header)
    print("|---" * 15 + "|")
    for name in args.robots:
        t0 = time.perf_counter()
        robot = walk.models(name)
        loaded = time.perf_counter() - t0
        for mode in args.modes:
            config = robots.config(name).replace(
                gait={"steps": args.steps}, planner={"iamr_mode": mode}
            )
            g = config.gait
            t0 = time.perf_counter()
            planned = walk.plan(config, robot)
            plan_s = time.perf_counter() - t0
            result, _ = walk.simulate(planned.pattern, config, robot=robot)
            m, check = result.metrics(), planned.check
            fell = f"yes ({m['fall_time_s']:.1f} s)" if m["fell"] else "no"
            speed = "-" if m["steady_speed_mps"] is None else f"{m['steady_speed_mps']:.3f} m/s"
            froude = "-" if m["froude"] is None else f"{m['froude']:.4f}"
            print(
                f"| {name} | {mode} | {g.stride_m:.3f} m, {g.single_support_s}/"
                f"{g.double_support_s} s | {fell} | {m['distance_m']:.2f} m | {speed} | "
                f"{froude} | {m['zmp_inside_support_ratio'] * 100:.1f} % | "
                f"{m['zmp_on_edge_ratio'] * 100:.1f} % | {m['torso_roll_pp_deg']:.2f}° | "
                f"{m['torso_pitch_pp_deg']:.2f}° | {m['foot_tilt_max_deg']:.1f}° | "
                f"{check['rms_x_m'] * 1e3:.2f} / {check['rms_y_m'] * 1e3:.2f} mm | "
                f"{loaded:.1f} s | {plan_s:.1f} s |",
                flush=True,
            )


if __name__ == "__main__":
    main()
