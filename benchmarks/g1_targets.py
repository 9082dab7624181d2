"""The G1's walk targets (issue 25): its default gait, closed and open loop, and the others'.

Run: ``.venv/bin/python benchmarks/g1_targets.py [--robot g1|g1_stiff] [--steps 20]
[--seeds 5] [--rows ...]``.
Rows (``--rows`` picks some): ``ideal`` (``multibody`` + ``dcm``, ideal profile),
``feedforward`` (the same with the stabilizer's feed-forward torques on, for a
configuration that turns them off),
``hardware`` (the same on the hardware profile, one row per seed), ``open`` (open loop,
ideal profile, ``multibody``, ``euler`` and ``zero``) and ``others`` (MARI-3 and Talos,
10 steps ``multibody`` + ``dcm``, ideal profile, to show that they are unchanged) and
``talos`` (Talos's own: 20 steps ``multibody`` + ``dcm``, ideal and hardware, one row per
seed, and open loop in the three modes, against the same targets).
Targets (ideal ``dcm``): no fall, ZMP inside ≥ 99.5 %, on edge ≤ 1 %, foot tilt ≤ 1°,
no flight phase, floor force peak ≤ 2× weight, swing foot on the floor ≤ 1 %, CoM RMS
≤ 10 mm; hardware: no fall on 5 seeds, inside ≥ 98 %, edge ≤ 3 %; open loop
``multibody``: no fall, edge ≤ 5 %; ``euler`` and ``zero``: no fall.
"""

from __future__ import annotations

import argparse
from typing import Any

from ezr import robots, walk
from ezr.params import Config
from ezr.provenance import print_provenance

#: (metric, column, scale, format) of each table column.
KEYS = (
    ("fell", "fell", 1.0, ""),
    ("zmp_inside_support_ratio", "inside %", 100.0, ".1f"),
    ("zmp_on_edge_ratio", "edge %", 100.0, ".1f"),
    ("foot_tilt_max_deg", "tilt deg", 1.0, ".2f"),
    ("airborne_s", "airborne ms", 1000.0, ".0f"),
    ("normal_force_peak_ratio", "force peak ×", 1.0, ".2f"),
    ("swing_contact_ratio", "swing on floor %", 100.0, ".1f"),
    ("com_rms_error_m", "CoM RMS mm", 1000.0, ".1f"),
    ("com_adjusted_rms_error_m", "CoM RMS adjusted mm", 1000.0, ".1f"),
    ("estimator_com_rms_m", "est. CoM mm", 1000.0, ".1f"),
)
ROWS = ("ideal", "feedforward", "hardware", "open", "others", "talos")


def _row(label: str, metrics: dict[str, Any]) -> str:
    cells = []
    for key, _, scale, fmt in KEYS:
        value = metrics.get(key)
        if key == "fell":
            cells.append(f"yes ({metrics['fall_time_s']:.2f} s)" if value else "no")
        elif value is None:
            cells.append("n/a")
        else:
            cells.append(format(value * scale, fmt))
    return f"| {label} | " + " | ".join(cells) + " |"


def _walk(config: Config, label: str) -> None:
    print(_row(label, walk.run(config).metrics), flush=True)


#: The G1 measured: ``g1`` (the vendor's drives) or ``g1_stiff`` (stiff servos), --robot.
ROBOT = "g1"


def _g1(steps: int, mode: str, stabilizer: str, **simulation: Any) -> Config:
    return robots.config(ROBOT).replace(
        gait={"steps": steps},
        planner={"iamr_mode": mode},
        stabilizer={"type": stabilizer},
        simulation=simulation,
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", choices=["g1", "g1_stiff"], default="g1")
    parser.add_argument("--steps", type=int, default=20)
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--rows", nargs="+", choices=ROWS, default=list(ROWS))
    args = parser.parse_args()
    global ROBOT
    ROBOT = args.robot
    print_provenance()
    print("| run | " + " | ".join(name for _, name, _, _ in KEYS) + " |")
    print("|---|" + "---|" * len(KEYS))
    n = args.steps
    if "ideal" in args.rows:
        _walk(_g1(n, "multibody", "dcm"), f"{ROBOT}, {n} steps, ideal, multibody + dcm")
    if "feedforward" in args.rows:
        config = _g1(n, "multibody", "dcm").replace(stabilizer={"feedforward": True})
        _walk(config, f"{ROBOT}, {n} steps, ideal, multibody + dcm with feed-forward")
    if "hardware" in args.rows:
        for seed in range(args.seeds):
            config = _g1(n, "multibody", "dcm", profile="hardware", seed=seed)
            _walk(config, f"{ROBOT}, {n} steps, hardware seed {seed}, multibody + dcm")
    if "open" in args.rows:
        for mode in ("multibody", "euler", "zero"):
            _walk(_g1(n, mode, "none"), f"{ROBOT}, {n} steps, ideal, {mode}, open loop")
    if "others" in args.rows:
        for name in ("mari3", "talos"):
            config = robots.config(name).replace(
                gait={"steps": 10}, planner={"iamr_mode": "multibody"}, stabilizer={"type": "dcm"}
            )
            _walk(config, f"{name}, 10 steps, ideal, multibody + dcm")
    if "talos" in args.rows:
        talos = robots.config("talos").replace(
            gait={"steps": n}, planner={"iamr_mode": "multibody"}, stabilizer={"type": "dcm"}
        )
        _walk(talos, f"talos, {n} steps, ideal, multibody + dcm")
        for seed in range(args.seeds):
            config = talos.replace(simulation={"profile": "hardware", "seed": seed})
            _walk(config, f"talos, {n} steps, hardware seed {seed}, multibody + dcm")
        for mode in ("multibody", "euler", "zero"):
            config = talos.replace(planner={"iamr_mode": mode}, stabilizer={"type": "none"})
            _walk(config, f"talos, {n} steps, ideal, {mode}, open loop")


if __name__ == "__main__":
    main()
