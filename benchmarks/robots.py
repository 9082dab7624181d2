"""Each packaged robot's default walk: 10 `multibody` steps, planned and played open loop.

Run: ``.venv/bin/python benchmarks/robots.py [--steps 10] [--modes multibody euler]``.
The gait is MARI-3's default scaled to each robot (:func:`ezr.params.scaled_gait`); the
table is the one on the documentation's robots page.
"""

from __future__ import annotations

import argparse
import os
import time

from ezr import plan, robots
from ezr.pipeline import multibody_check
from ezr.provenance import print_provenance
from ezr.robots import robot_names
from ezr.robots.model import load_model
from ezr.sim.simulate import simulate


def main() -> None:
    print_provenance()
    os.environ.setdefault("MUJOCO_GL", "egl")
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=10)
    parser.add_argument("--modes", nargs="+", default=["multibody"])
    args = parser.parse_args()
    header = ("| robot | mode | gait | fell | distance | speed | Froude | ZMP inside | on edge | "
              "roll p-p | pitch p-p | foot tilt | plan ZMP RMS x/y | plan time |")  # fmt: skip
    print(header)
    print("|---" * 14 + "|")
    for name in robot_names():
        for mode in args.modes:
            config = robots.config(name).replace(
                gait={"steps": args.steps}, planner={"iamr_mode": mode}
            )
            g = config.gait
            t0 = time.perf_counter()
            pattern = plan(config)
            if pattern.q is None:
                from ezr.pipeline import add_joints

                pattern = add_joints(pattern)
            planned = time.perf_counter() - t0
            _, check = multibody_check(pattern, load_model(robot=name))
            m = simulate(pattern).metrics()
            leg = config.robot.leg_length_m
            froude = m["mean_speed_mps"] ** 2 / (config.planner.gravity_mps2 * leg)
            fell = f"yes ({m['fall_time_s']:.1f} s)" if m["fell"] else "no"
            print(
                f"| {name} | {mode} | {g.stride_m:.3f} m, {g.single_support_s}/"
                f"{g.double_support_s} s | {fell} | {m['distance_m']:.2f} m | "
                f"{m['mean_speed_mps']:.3f} m/s | {froude:.4f} | "
                f"{m['zmp_inside_support_ratio'] * 100:.1f} % | "
                f"{m['zmp_on_edge_ratio'] * 100:.1f} % | {m['torso_roll_pp_deg']:.2f}° | "
                f"{m['torso_pitch_pp_deg']:.2f}° | {m['foot_tilt_max_deg']:.1f}° | "
                f"{check['rms_x_m'] * 1e3:.2f} / {check['rms_y_m'] * 1e3:.2f} mm | "
                f"{planned:.1f} s |",
                flush=True,
            )


if __name__ == "__main__":
    main()
