"""Which of the hardware profile's differences a robot's stabilized walk survives, each alone.

Run: ``.venv/bin/python benchmarks/profile_parts.py [--robot g1] [--steps 20]
[--seed 0] [--set section.key=value ...] [--without PART ... | --parts PART ...]
[--seeds 0 1 2 3 4]``
(``--set`` changes the robot's configuration, e.g. ``--set
stabilizer.dcm_integral_gain_per_s=1``). The robot's default gait, ``multibody`` +
``dcm``, is walked on the ideal profile with one of the hardware profile's differences at
a time (sensor delay, each sensor's noise, the mass and CoM errors, the softer contact),
then on the whole hardware profile; the servo changes are left out (a model with measured
drives keeps its own: the hardware profile does not change them either). With
``--without``, the whole hardware profile less those differences instead, on each of
``--seeds``; with ``--parts``, those differences alone, each on each of ``--seeds``. Two
walks at a time.
"""

from __future__ import annotations

import argparse
import dataclasses
from concurrent.futures import ProcessPoolExecutor

from ezr.provenance import print_provenance

#: The differences tried alone (the contact's time constant with its damping ratio).
PARTS = (
    "delay_ticks",
    "encoder_noise_rad",
    "quat_noise",
    "gyro_noise_rps",
    "accel_noise_mps2",
    "force_noise_n",
    "torque_noise_nm",
    "mass_error",
    "com_error",
    "contact_timeconst_s",
)


def _walk(job: tuple[str, str, int, int, dict[str, dict[str, float]]]) -> str:
    import ezr.walk as walk
    from ezr.robots import get_robot
    from ezr.sim.profile import HARDWARE, IDEAL
    from ezr.sim.simulate import simulate

    part, robot, steps, seed, changes = job
    without = part.split("+")[1:] if part.startswith("without") else []
    base = get_robot(robot).config()
    config = base.replace(
        gait={"steps": steps}, planner={"iamr_mode": "multibody"}, stabilizer={"type": "dcm"}
    ).replace(**changes)
    models = walk.models(robot)
    planned = walk.plan(config, models)
    if part == "hardware":
        profile = HARDWARE
    elif without:
        profile = dataclasses.replace(HARDWARE, **{name: 0 for name in without})
    else:
        alone = {part: getattr(HARDWARE, part)}
        if part == "contact_timeconst_s":
            alone["contact_dampratio"] = HARDWARE.contact_dampratio
        profile = dataclasses.replace(IDEAL, name="hardware", **alone)
    result = simulate(
        planned.pattern,
        model=models.scene,
        stabilizer=walk.make_stabilizer(config, models),
        profile=profile,
        seed=seed,
    )
    m = result.metrics()
    fell = f"yes ({result.fall_time:.2f} s)" if result.fell else "no"
    label = f"hardware without {', '.join(without)}" if without else part
    label = f"{label}, seed {seed}"
    return (
        f"| {label} | {getattr(HARDWARE, part, '-')} | {fell} | "
        f"{100 * m['zmp_inside_support_ratio']:.1f} | {1000 * m['com_rms_error_m']:.1f} |"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", default="g1")
    parser.add_argument("--steps", type=int, default=20)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--set", nargs="*", default=[], metavar="SECTION.KEY=VALUE")
    parser.add_argument("--without", nargs="*", default=[], choices=PARTS, metavar="PART")
    parser.add_argument("--parts", nargs="*", default=[], choices=PARTS, metavar="PART")
    parser.add_argument("--seeds", nargs="*", type=int, default=[0, 1, 2, 3, 4])
    args = parser.parse_args()
    changes: dict[str, dict[str, float]] = {}
    for item in args.set:
        key, value = item.split("=", 1)
        section, name = key.split(".", 1)
        changes.setdefault(section, {})[name] = float(value)
    print_provenance()
    print(f"{args.robot}, {args.steps} steps, multibody + dcm, seed {args.seed}, {changes}\n")
    print("| difference alone | value | fell | inside % | CoM RMS mm |")
    print("|---|---|---|---|---|")
    jobs = [(p, args.robot, args.steps, args.seed, changes) for p in (*PARTS, "hardware")]
    if args.without:
        part = "+".join(["without", *args.without])
        jobs = [(part, args.robot, args.steps, seed, changes) for seed in args.seeds]
    elif args.parts:
        jobs = [(p, args.robot, args.steps, seed, changes) for p in args.parts
                for seed in args.seeds]  # fmt: skip
    with ProcessPoolExecutor(max_workers=2) as pool:
        for line in pool.map(_walk, jobs):
            print(line, flush=True)


if __name__ == "__main__":
    main()
