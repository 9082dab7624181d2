"""The pendulum's bound on the pushes of ``examples/stabilizer_push.toml``.

Run: ``.venv/bin/python benchmarks/push_bounds.py [--robot mari3] [FORCE_N ...]``. For
the push spec's walk (6 steps of the robot's default gait, ``multibody`` plan; 0.1 s at
mid single support of step 3, on the right foot) and each of its four directions: the
largest push the linear inverted pendulum survives with the ZMP held on the sole's far
edge from the push's first instant (:func:`ezr.sim.capture.push_bound`), with the
ankles alone and with one step adjusted by as much as the robot's stabilizer's
``step_max_m`` / ``step_inward_m`` allow; on the whole sole and inside the stabilizer's
``zmp_margin_m``; for the push at the CoM (the pendulum's bound) and at the torso's CoM
on a robot tipping as one rigid body. Then, for each force given (default 240 N, twice
what open loop survives), how far the landing foot must move to stop it (at the CoM).
Last, inside the margin at the CoM: with two steps (the second, the support foot's,
adjusted as well), after the plan's single support of the landed foot and after shorter
ones (0.3, 0.2, 0.1 s), which a stabilizer that advanced that step would need.
"""

from __future__ import annotations

import argparse

import mujoco
import numpy as np

from ezr import robots
from ezr.pattern import Pattern
from ezr.pipeline import plan_pattern
from ezr.provenance import print_provenance
from ezr.robots.model import load_model
from ezr.sim.capture import AnkleReach, ankle_reach, push_bound
from ezr.sim.perturb import Perturbation, push_body

#: The landed foot's single supports (before the second step) of the two-step bounds [s].
SECOND_SUPPORTS_S = (None, 0.3, 0.2, 0.1)

DIRECTIONS = {
    0: "forward (0°)",
    90: "to the left (90°), toward the swing foot",
    180: "backward (180°)",
    270: "to the right (270°), toward the support foot's outside (a cross-over step)",
}


def main(robot: str, forces: list[float]) -> None:
    print_provenance()
    config = robots.config(robot).replace(gait={"steps": 6}, planner={"iamr_mode": "multibody"},
                                          stabilizer={"type": "dcm"})  # fmt: skip
    model = load_model(scene=False, robot=robot)
    pattern = plan_pattern(config, model=model)
    half = (config.robot.foot_length_m / 2, config.robot.foot_width_m / 2)
    gains = config.stabilizer
    limits = {"step_max_m": gains.step_max_m, "step_inward_m": gains.step_inward_limit_m}
    push = Perturbation(push_force_n=1.0).push(pattern)
    assert push is not None and pattern.q is not None and pattern.joint_names is not None
    k = int(np.searchsorted(pattern.t, push.start_s))
    data = mujoco.MjData(model)
    data.qpos[:3], data.qpos[3:7] = pattern.base_pos[k], pattern.base_quat[k]
    for name, angle in zip(pattern.joint_names, pattern.q[k], strict=True):
        data.qpos[model.jnt_qposadr[model.joint(str(name)).id]] = angle
    mujoco.mj_kinematics(model, data)
    torso = model.body(push_body(model, "torso", robot)).id
    height = float(data.xipos[torso, 2] - pattern.foot_right[k, 2])
    print(f"push at the torso's CoM, {height:.3f} m above the sole; CoM "
          f"{pattern.com_pos[k, 2] - pattern.foot_right[k, 2]:.3f} m")  # fmt: skip
    print(f"sole half size {half[0]:.3f} x {half[1]:.3f} m, zmp_margin_m {gains.zmp_margin_m}, "
          f"step_max_m {gains.step_max_m}, step_inward_m {gains.step_inward_limit_m}")  # fmt: skip
    cells = " | ".join(f"step for {f:.0f} N (margin) [cm]" for f in forces)
    heads = ("ankles [N] | ankles, margin [N] | + one step [N] | + one step, margin [N] | "
             "rigid, torso: ankles, margin [N] | rigid, torso: + one step, margin [N]")  # fmt: skip
    print(f"| push | {heads} | {cells} |")
    print("|---|" + "---|" * (6 + len(forces)))
    for heading, label in DIRECTIONS.items():
        row = []
        push = Perturbation(push_force_n=1.0, push_direction_deg=heading).push(pattern)
        assert push is not None
        for margin, at in ((0.0, None), (gains.zmp_margin_m, None), (gains.zmp_margin_m, height)):
            b = push_bound(pattern, push, half, zmp_margin_m=margin, push_height_m=at, **limits)
            row.append((b.ankle_n, b.step_n))
        steps = []
        for force in forces:
            push = Perturbation(push_force_n=force, push_direction_deg=heading).push(pattern)
            assert push is not None
            full = push_bound(pattern, push, half, **limits).step_needed_m
            inner = push_bound(pattern, push, half, zmp_margin_m=gains.zmp_margin_m,
                               **limits).step_needed_m  # fmt: skip
            steps.append(f"{100 * full:.1f} ({100 * inner:.1f})")
        order = (row[0][0], row[1][0], row[0][1], row[1][1], row[2][0], row[2][1])
        bounds = " | ".join(f"{n:.0f}" for n in order)
        print(f"| {label} | {bounds} | " + " | ".join(steps) + " |")
    _two_steps(pattern, half, gains.zmp_margin_m, limits)
    _ankle_torque(pattern, half, gains.zmp_margin_m, limits, ankle_reach(model, robot))


def _two_steps(
    pattern: Pattern, half: tuple[float, float], margin: float, limits: dict[str, float]
) -> None:
    """The two-step bounds' table, inside the margin, at the CoM."""
    heads = " | ".join("the plan's" if t is None else f"{t:g} s" for t in SECOND_SUPPORTS_S)
    print("\ntwo steps, inside the margin, at the CoM, after the landed foot's single support of:")
    print(f"| push | + one step [N] | {heads} [N] |")
    print("|---|---|" + "---|" * len(SECOND_SUPPORTS_S))
    for heading, label in DIRECTIONS.items():
        push = Perturbation(push_force_n=1.0, push_direction_deg=heading).push(pattern)
        assert push is not None
        bounds = [push_bound(pattern, push, half, zmp_margin_m=margin, second_support_s=t,
                             **limits) for t in SECOND_SUPPORTS_S]  # fmt: skip
        cells = " | ".join(f"{b.two_steps_n:.0f}" for b in bounds)
        print(f"| {label} | {bounds[0].step_n:.0f} | {cells} |")


def _ankle_torque(
    pattern: Pattern,
    half: tuple[float, float],
    margin: float,
    limits: dict[str, float],
    reach: AnkleReach,
) -> None:
    """The bounds with each sole's CoP where the ankle's torque can hold it, inside the margin."""
    (ax, ay), (pitch, roll) = reach.offset_m, reach.torque_nm
    print(f"\nthe ankle's torque (axes {1e3 * ax:+.1f}, {1e3 * ay:+.1f} mm from the sole "
          f"center, pitch / roll limits {pitch:g} / {roll:g} N·m), inside the margin, at the "
          "CoM:")  # fmt: skip
    print("| push | ankles [N] | + one step [N] | + two steps [N] "
          "| the same on the whole sole's CoP [N] |")  # fmt: skip
    print("|---|---|---|---|---|")
    for heading, label in DIRECTIONS.items():
        push = Perturbation(push_force_n=1.0, push_direction_deg=heading).push(pattern)
        assert push is not None
        weak = push_bound(pattern, push, half, zmp_margin_m=margin, ankles=reach, **limits)
        sole = push_bound(pattern, push, half, zmp_margin_m=margin, **limits)
        print(
            f"| {label} | {weak.ankle_n:.0f} | {weak.step_n:.0f} | {weak.two_steps_n:.0f} "
            f"| {sole.ankle_n:.0f} / {sole.step_n:.0f} / {sole.two_steps_n:.0f} |"
        )


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", default="mari3", choices=robots.robot_names())
    parser.add_argument("forces", nargs="*", type=float, default=[240.0])
    args = parser.parse_args()
    main(args.robot, args.forces)
