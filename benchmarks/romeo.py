"""Romeo's walk targets (issue 30): its default gait, closed and open loop.

Run: ``.venv/bin/python benchmarks/romeo.py [--steps 20] [--seeds 5]``.
Rows: 20 steps ``multibody`` + ``dcm`` on the ideal profile, on the hardware profile (one
row per seed), and open loop (``multibody``, ideal). Targets: ideal ``dcm`` no fall,
inside ≥ 99.5 %, edge ≤ 1 %, tilt ≤ 1°; hardware no fall, inside ≥ 98 %; open loop
``multibody`` no fall.
"""

from __future__ import annotations

import argparse

from ezr import robots, walk
from ezr.provenance import print_provenance

#: (metric, column, scale, format) of each table column.
KEYS = (
    ("zmp_inside_support_ratio", "inside %", 100.0, ".1f"),
    ("zmp_on_edge_ratio", "edge %", 100.0, ".1f"),
    ("foot_tilt_max_deg", "tilt deg", 1.0, ".2f"),
    ("airborne_s", "airborne ms", 1000.0, ".0f"),
    ("normal_force_peak_ratio", "force peak ×", 1.0, ".2f"),
    ("com_rms_error_m", "CoM RMS mm", 1000.0, ".1f"),
    ("torque_saturated_ratio", "saturated %", 100.0, ".1f"),
)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20)
    parser.add_argument("--seeds", type=int, default=5)
    args = parser.parse_args()
    print_provenance()
    print("| walk | fell | " + " | ".join(k[1] for k in KEYS) + " | saturated joint |")
    print("|---|---|" + "---|" * (len(KEYS) + 1))
    base = robots.config("romeo").replace(
        gait={"steps": args.steps}, planner={"iamr_mode": "multibody"}
    )
    walks = [("dcm, ideal", {"type": "dcm"}, {"profile": "ideal"})]
    walks += [(f"dcm, hardware seed {s}", {"type": "dcm"}, {"profile": "hardware", "seed": s})
              for s in range(args.seeds)]  # fmt: skip
    walks.append(("open loop, ideal", {"type": "none"}, {"profile": "ideal"}))
    for label, stabilizer, simulation in walks:
        m = walk.run(base.replace(stabilizer=stabilizer, simulation=simulation)).metrics
        fell = f"yes ({m['fall_time_s']:.2f} s)" if m["fell"] else "no"
        cells = [format(m[k] * scale, fmt) for k, _, scale, fmt in KEYS]
        print(f"| {label} | {fell} | " + " | ".join(cells) + f" | {m['torque_saturated_joint']} |",
              flush=True)  # fmt: skip


if __name__ == "__main__":
    main()
