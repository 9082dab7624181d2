"""One pushed walk with the DCM stabilizer, traced: where the ZMP is asked for and where it goes.

Run: ``.venv/bin/python benchmarks/push_trace.py [--robot g1] [--force 40] [--direction 0]
[--profile hardware] [--seed 0] [--steps 6] [--every 25] [--until 3.5]``. The push is
the sweeps' (0.1 s on the torso at mid single support of the third step, on the right
foot: :class:`ezr.sim.perturb.Perturbation`). Every ``--every`` ticks from the push's
start to ``--until`` [s] (or the fall) it prints, along the push: the support, the
stabilizer's desired ZMP, the measured ZMP and the plan's, the DCM estimate and its
reference, each from the current support sole's center (the rear one's in double
support); the support ankle's offset and the floor torque about its sole center, both
about the horizontal axis across the push; how far along the push the measured ZMP is
from the support ankle's joint across it (pitch for a push closer to forward or
backward, roll otherwise) and the torque that asks of the joint (the foot's normal force
times it, the foot's own inertia neglected) against its actuator's limit; and the ZMP's
margin inside the support polygon.
"""

from __future__ import annotations

import argparse

import mujoco
import numpy as np

from ezr import robots, walk
from ezr.pattern import SUPPORT_LEFT
from ezr.provenance import print_provenance
from ezr.robots.registry import get_robot
from ezr.sim.capture import ankle_reach
from ezr.sim.perturb import Perturbation
from ezr.sim.result import SimulationResult


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", default="g1", choices=robots.robot_names())
    parser.add_argument("--force", type=float, default=40.0, help="[N]")
    parser.add_argument("--direction", type=float, default=0.0, help="[deg], 0 forward")
    parser.add_argument("--profile", default="hardware", choices=["ideal", "hardware"])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--steps", type=int, default=6)
    parser.add_argument("--every", type=int, default=25, help="ticks between rows")
    parser.add_argument("--until", type=float, default=None, help="[s]; default the end")
    args = parser.parse_args()
    print_provenance()
    config = robots.config(args.robot).replace(
        gait={"steps": args.steps}, planner={"iamr_mode": "multibody"},
        stabilizer={"type": "dcm"}, simulation={"profile": args.profile, "seed": args.seed},
    )  # fmt: skip
    push = Perturbation(push_force_n=args.force, push_direction_deg=args.direction)
    done = walk.run(config, perturb=push)
    r, c, applied = done.result, done.result.control, done.push
    assert applied is not None
    d = np.array([np.cos(np.radians(args.direction)), np.sin(np.radians(args.direction))])
    scene = walk.models(args.robot).scene
    across = np.array([-d[1], d[0]])  # the horizontal axis across the push
    pitch = abs(d[0]) >= abs(d[1])
    ankle_joint = {side: scene.joint(get_robot(args.robot).leg_joints[side][4 if pitch else 5]).id
                   for side in ("left", "right")}  # fmt: skip
    torque = ankle_reach(scene, args.robot).torque_nm[0 if pitch else 1]  # the two sides alike
    limit = "none" if torque == np.inf else f"{torque:.0f}"
    print(f"{args.robot}, {args.profile} seed {args.seed}: {args.force:g} N at "
          f"{args.direction:g}° from {applied.start_s:.3f} s for {applied.duration_s:g} s; "
          f"fell: {r.fall_time if r.fell else 'no'}")  # fmt: skip
    print("lengths along the push from the support sole's center [mm]; torques [N·m]")
    print("| t [s] | support | ZMP desired | measured | plan's | DCM | DCM ref "
          "| ankle offset [rad] | floor torque | ZMP from the ankle | ankle torque (limit) "
          "| ZMP margin [mm] |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    data = mujoco.MjData(scene)
    end = r.t[-1] if args.until is None else args.until
    if r.fell and r.fall_time is not None:
        end = min(end, r.fall_time)
    k0, k1 = np.searchsorted(r.t, [applied.start_s, end])
    for k in range(int(k0), int(k1), args.every):
        side = _support_side(int(r.support[k]), r, k, d)
        i = 0 if side == "left" else 1
        sole = (r.sole_left if side == "left" else r.sole_right)[k, :2]

        def along(point: np.ndarray, sole: np.ndarray = sole) -> str:
            return f"{1e3 * float((point[:2] - sole) @ d):.1f}"

        data.qpos[:] = r.qpos[k]
        mujoco.mj_kinematics(scene, data)
        ankle = data.xanchor[ankle_joint[side], :2]
        lever = float((r.zmp[k, :2] - ankle) @ d)
        normal = float((r.grf_left if side == "left" else r.grf_right)[k])
        print(f"| {r.t[k]:.3f} | {'double' if r.support[k] == 0 else side} "
              f"| {along(c['zmp_desired'][k])} | {along(r.zmp[k])} | {along(r.zmp_ref[k])} "
              f"| {along(c['dcm'][k])} | {along(c['dcm_ref'][k])} "
              f"| {float(c['ankle_offset'][k, i] @ across):+.3f} "
              f"| {float(c['ankle_torque'][k, i] @ across):+.1f} "
              f"| {1e3 * lever:.1f} | {normal * lever:.1f} ({limit}) "
              f"| {1e3 * r.zmp_margin[k]:.1f} |")  # fmt: skip


def _support_side(code: int, r: SimulationResult, k: int, d: np.ndarray) -> str:
    """The support foot's side; in double support the rear one along the push ``d``."""
    if code != 0:
        return "left" if code == SUPPORT_LEFT else "right"
    return "left" if float((r.sole_left[k, :2] - r.sole_right[k, :2]) @ d) < 0.0 else "right"


if __name__ == "__main__":
    main()
