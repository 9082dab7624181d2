"""MARI-3's fast walk (``examples/fast.toml``) on the hardware profile, walk by walk and by part.

Run (one walk at a time, each plan computed once per process)::

    PYTHONPATH=src .venv/bin/python benchmarks/fast_hardware.py [--config examples/fast.toml]
        [--set section.key=value ...] [--profile hardware] [--seeds 0 1 2 3 4]
        [--alone PART ...] [--without PART ...]

``--set`` changes the configuration (e.g. ``--set stabilizer.pelvis_gain_per_s=5
gait.stride_m=0.25``). Without ``--alone``/``--without`` the walk runs on ``--profile``
(``ideal`` or ``hardware``) for each seed. ``--alone PART`` walks the ideal profile with that
one difference of the hardware profile, ``--without PART`` the whole hardware profile less
it, for each seed (:data:`PARTS`; ``all`` for each of them in turn). Each walk prints one row:
fell, steady speed, the single support's ZMP on the edge, the largest foot tilt, the time
airborne, the servo torque saturated (share of the walk, joint), the worst joint tracking
error against the plan, the first time the ZMP reached the edge, the swing foot's earliest
touch-down before its planned landing, and the plan's feasibility problems.
"""

from __future__ import annotations

import argparse
import dataclasses
from typing import Any

import numpy as np

#: The hardware profile's differences, by part name: the profile fields each part sets.
PARTS: dict[str, tuple[str, ...]] = {
    "servo": ("servo_scale",),
    "losses": ("joint_damping", "joint_friction"),
    "delay": ("delay_ticks",),
    "noise": ("encoder_noise_rad", "quat_noise", "gyro_noise_rps", "accel_noise_mps2",
              "force_noise_n", "torque_noise_nm"),
    "mass": ("mass_error",),
    "com": ("com_error",),
    "contact": ("contact_timeconst_s", "contact_dampratio"),
}  # fmt: skip
#: Each sensor's noise, a part of its own (``all`` does not include these).
NOISES = {f: (f,) for f in PARTS["noise"]}

_PLANS: dict[str, Any] = {}


def _profile(alone: str | None, without: str | None, name: str) -> Any:
    """The profile of one walk: ideal + one part, hardware less one part, or by name."""
    from ezr.sim.profile import HARDWARE, IDEAL, get_profile

    if alone is not None:
        fields = {f: getattr(HARDWARE, f) for f in {**PARTS, **NOISES}[alone]}
        return dataclasses.replace(IDEAL, name="hardware", **fields)
    if without is not None:
        fields = {f: getattr(IDEAL, f) for f in {**PARTS, **NOISES}[without]}
        return dataclasses.replace(HARDWARE, **fields)
    return get_profile(name)


def _config(path: str, sets: list[str]) -> Any:
    """The walk's configuration: the file with ``section.key=value`` changes."""
    from ezr.config_file import load_config

    config = load_config(path)
    changes: dict[str, dict[str, Any]] = {}
    for item in sets:
        key, value = item.split("=", 1)
        section, name = key.split(".", 1)
        default = getattr(getattr(config, section), name)
        if isinstance(default, bool):
            parsed: Any = value.lower() in ("1", "true", "yes")
        elif isinstance(default, int):
            parsed = int(value)
        elif isinstance(default, float):
            parsed = float(value)
        else:
            parsed = value
        changes.setdefault(section, {})[name] = parsed
    return config.replace(**changes)


def _planned(config: Any) -> tuple[Any, Any, int]:
    """The plan (computed once per gait), the models and the plan's feasibility problems."""
    import ezr.walk as walk
    from ezr.sim.feasibility import feasibility

    key = repr((config.robot, config.gait, config.footsteps, config.planner))
    if key not in _PLANS:
        models = walk.models(config.robot.name)
        planned = walk.plan(config, models)
        problems = feasibility(planned.pattern).problems
        for p in problems:
            print(f"  plan problem: {p.line()}", flush=True)
        _PLANS[key] = (planned.pattern, models, len(problems))
    return _PLANS[key]


def _tracking(result: Any, pattern: Any, models: Any) -> tuple[float, str]:
    """The largest joint tracking error against the plan [deg] and its joint."""
    m = models.scene
    names = [str(n) for n in pattern.joint_names]
    adr = [int(m.jnt_qposadr[m.joint(n).id]) for n in names]
    planned = np.column_stack(
        [np.interp(result.t, pattern.t, pattern.q[:, j]) for j in range(len(names))]
    )
    error = np.abs(result.qpos[:, adr] - planned)
    j = int(np.argmax(error.max(axis=0)))
    return float(np.degrees(error[:, j].max())), names[j]


def _early_touchdown(result: Any) -> float:
    """The swing foot's earliest touch-down before its single support ends [ms] (0: none)."""
    from ezr.pattern import SUPPORT_LEFT

    worst = 0.0
    for start, end, foot in result.single_support_intervals():
        inside = (result.t >= start) & (result.t < end)
        swing = result.grf_right if foot == SUPPORT_LEFT else result.grf_left
        touched = inside & (result.t > start + 0.05) & (swing > 0.0)
        if touched.any():
            worst = max(worst, 1000.0 * (end - float(result.t[np.argmax(touched)])))
    return worst


def _first_edge(result: Any) -> float | None:
    """The first time the single support's ZMP is on its sole's edge [s]."""
    from ezr.pattern import SUPPORT_DOUBLE
    from ezr.sim.result import ZMP_EDGE_BAND_M

    on = (result.support != SUPPORT_DOUBLE) & (
        np.abs(np.nan_to_num(result.zmp_margin, nan=np.inf)) <= ZMP_EDGE_BAND_M
    )
    return float(result.t[np.argmax(on)]) if on.any() else None


def walk_row(config: Any, profile: Any, seed: int, label: str) -> str:
    """Walk ``config`` on ``profile`` with ``seed``; one table row."""
    import ezr.walk as walk
    from ezr.sim.simulate import simulate

    pattern, models, problems = _planned(config)
    result = simulate(
        pattern,
        model=models.scene,
        stabilizer=walk.make_stabilizer(config, models),
        profile=profile,
        seed=seed,
    )
    m = result.metrics()
    fell = f"yes ({result.fall_time:.2f} s)" if result.fell else "no"
    speed = m["steady_speed_mps"]
    track, joint = _tracking(result, pattern, models)
    edge = _first_edge(result)
    sat = result.torque_saturation
    acts = result.meta.get("actuators", [])
    k = int(np.argmax(sat)) if len(sat) else 0
    return (
        f"| {label} | {seed} | {fell} | {'-' if speed is None else f'{speed:.3f}'} | "
        f"{100 * m['zmp_on_edge_ratio']:.1f} | {m['foot_tilt_max_deg']:.2f} | "
        f"{1000 * m['airborne_s']:.0f} | {100 * float(sat[k]) if len(sat) else 0:.1f} "
        f"{acts[k] if acts else ''} | {track:.1f} {joint} | "
        f"{'-' if edge is None else f'{edge:.2f}'} | {_early_touchdown(result):.0f} | "
        f"{problems} |"
    )


HEADER = (
    "| walk | seed | fell | steady m/s | edge % | tilt deg | airborne ms | saturated % | "
    "worst tracking deg | first edge s | earliest touch-down ms | plan problems |\n"
    "|---|---|---|---|---|---|---|---|---|---|---|---|"
)


def main() -> None:
    """Parse the arguments and print one row per walk."""
    from ezr.provenance import print_provenance

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default="examples/fast.toml")
    parser.add_argument("--set", nargs="*", default=[], metavar="SECTION.KEY=VALUE")
    parser.add_argument("--profile", default="hardware", choices=("ideal", "hardware"))
    parser.add_argument("--seeds", nargs="*", type=int, default=[0, 1, 2, 3, 4])
    parser.add_argument("--alone", nargs="*", default=[], choices=(*PARTS, *NOISES, "all"))
    parser.add_argument("--without", nargs="*", default=[], choices=(*PARTS, *NOISES, "all"))
    parser.add_argument(
        "--variant",
        action="append",
        default=[],
        metavar="'SETS'",
        help="walk each of these too: space-separated section.key=value",
    )
    parser.add_argument("--plan-only", action="store_true", help="print the plans' problems")
    args = parser.parse_args()
    print_provenance()
    print(f"{args.config} {' '.join(args.set)}\n\n{HEADER}", flush=True)
    for variant in args.variant or [""]:
        config = _config(args.config, [*args.set, *variant.split()])
        if args.plan_only:
            print(f"{variant}: {_planned(config)[2]} plan problems", flush=True)
            continue
        _walks(args, config, variant)


def _walks(args: argparse.Namespace, config: Any, variant: str) -> None:
    """One row per part and seed of ``config``'s walk (``variant``: its changes)."""
    alone = list(PARTS) if "all" in args.alone else args.alone
    without = list(PARTS) if "all" in args.without else args.without
    jobs: list[tuple[str | None, str | None, str]] = [(p, None, f"{p} alone") for p in alone]
    jobs += [(None, p, f"hardware without {p}") for p in without]
    if not jobs:
        jobs = [(None, None, args.profile)]
    for part, less, name in jobs:
        label = f"{name}, {variant}" if variant else name
        for seed in args.seeds:
            profile = _profile(part, less, args.profile)
            print(walk_row(config, profile, seed, label), flush=True)


if __name__ == "__main__":
    main()
