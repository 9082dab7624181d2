"""The closed-loop targets: the tables of the documentation's stabilizer page.

Run: ``.venv/bin/python benchmarks/closed_loop_targets.py``. Default gait, 20 steps:

1. ideal profile, ``multibody`` plan, DCM stabilizer, with feed-forward torques (the
   default) and without;
2. hardware profile (seed 0), ``multibody`` plan, DCM stabilizer, the same two;
3. hardware profile, open loop (``none``), in every IAMR mode of the comparison;

then lateral pushes (+y, 0.1 s, at the middle of the 2nd single support of a 4-step
``multibody`` walk, on the left foot, and of the 3rd, on the right foot; ideal profile)
with and without the stabilizer.
"""

from __future__ import annotations

from ezr.control.dcm import DcmStabilizer
from ezr.params import Config
from ezr.params.loop import StabilizerParams
from ezr.pipeline import plan_pattern
from ezr.provenance import print_provenance
from ezr.sim.loop import Push
from ezr.sim.simulate import simulate

KEYS = (
    ("fell", "fell", 1.0, ""),
    ("zmp_inside_support_ratio", "inside %", 100.0, ".1f"),
    ("zmp_on_edge_ratio", "edge %", 100.0, ".1f"),
    ("swing_contact_ratio", "swing on floor %", 100.0, ".1f"),
    ("com_rms_error_m", "CoM RMS mm", 1000.0, ".1f"),
    ("torso_roll_pp_deg", "roll p-p deg", 1.0, ".2f"),
    ("torso_pitch_pp_deg", "pitch p-p deg", 1.0, ".2f"),
    ("foot_tilt_max_deg", "tilt deg", 1.0, ".2f"),
    ("estimator_com_rms_m", "est. CoM mm", 1000.0, ".1f"),
)


def _row(label: str, metrics: dict) -> str:  # type: ignore[type-arg]
    cells = []
    for key, _, scale, fmt in KEYS:
        value = metrics[key]
        if key == "fell":
            cells.append(f"{metrics['fall_time_s']:.2f} s" if value else "no")
        elif value is None:
            cells.append("n/a")
        else:
            cells.append(format(value * scale, fmt))
    return f"| {label} | " + " | ".join(cells) + " |"


def main() -> None:
    print_provenance()
    print("| run | " + " | ".join(name for _, name, _, _ in KEYS) + " |")
    print("|---|" + "---|" * len(KEYS))
    patterns = {
        mode: plan_pattern(Config().replace(gait={"steps": 20}, planner={"iamr_mode": mode}))
        for mode in ("euler", "zero", "multibody")
    }
    dcm = StabilizerParams(type="dcm")  # with feed-forward torques (the default)
    no_feedforward = StabilizerParams(type="dcm", feedforward=False)
    for profile in ("ideal", "hardware"):
        for label, params in (("dcm", dcm), ("dcm without feed-forward", no_feedforward)):
            stabilizer = DcmStabilizer(params)
            result = simulate(patterns["multibody"], stabilizer=stabilizer, profile=profile)
            print(_row(f"{profile}, multibody + {label}", result.metrics()))
    for mode, pattern in patterns.items():
        print(_row(f"hardware, {mode}, none", simulate(pattern, profile="hardware").metrics()))
    short = plan_pattern(Config().replace(gait={"steps": 4}, planner={"iamr_mode": "multibody"}))
    singles = [p for p in short.phases if p["kind"] == "single"]
    # +y pushes at mid single support: on the left foot (toward the support foot's
    # outside) and on the right foot (toward the swing foot, which can step out).
    times = {
        "support": 0.5 * (singles[1]["t_start"] + singles[1]["t_end"]),
        "swing": 0.5 * (singles[2]["t_start"] + singles[2]["t_end"]),
    }
    print()
    print("| lateral push [N] | to the support side: none | dcm | to the swing side: none | dcm |")
    print("|---|---|---|---|---|")
    for force in (60.0, 100.0, 140.0, 160.0, 200.0):
        cells = []
        for t_push in times.values():
            push = Push(force=(0.0, force, 0.0), start_s=t_push)
            for stabilizer in (None, DcmStabilizer(dcm)):
                fell = simulate(short, push=push, stabilizer=stabilizer).fell
                cells.append("falls" if fell else "walks")
        print(f"| {force:g} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
