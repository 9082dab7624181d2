"""The walkable envelope: stride × timing × IAMR mode, 10 steps each, in closed loop.

Run: ``.venv/bin/python benchmarks/envelope.py [--out out/envelope] [--workers 2]``.

For every stride in 0.04-0.18 m and single/double support timing (0.2/0.1), (0.3/0.1),
(0.4/0.2), (0.5/0.2) s, it plans the default walk in each of ``multibody``, ``euler`` and
``zero`` (with IK), plays it open loop in MuJoCo (no stabilizer) and records whether it
walked *cleanly*: no fall, and no planned support foot tilting more than 2° (the foot
rolling over an edge). A plan that fails (out of reach, no convergence) is a row too.
Writes ``envelope.csv`` (one row per walk) and ``envelope.md`` (the table per mode and
the fastest clean walk per mode with its Froude number v² / (g · leg length)).
"""

from __future__ import annotations

import argparse
import csv
import itertools
import os
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

STRIDES = (0.04, 0.06, 0.08, 0.10, 0.12, 0.14, 0.16, 0.18)
TIMINGS = ((0.2, 0.1), (0.3, 0.1), (0.4, 0.2), (0.5, 0.2))
MODES = ("multibody", "euler", "zero")
STEPS = 10
TILT_LIMIT_DEG = 2.0


def walk(point: tuple[str, float, float, float]) -> dict[str, Any]:
    os.environ.setdefault("MUJOCO_GL", "egl")
    from ezr.errors import EzrError
    from ezr.params import Config
    from ezr.pipeline import multibody_check, plan_pattern
    from ezr.robots.model import load_model
    from ezr.sim.simulate import simulate

    mode, stride, t_ss, t_ds = point
    row: dict[str, Any] = {"mode": mode, "stride_m": stride, "single_support_s": t_ss,
                           "double_support_s": t_ds}  # fmt: skip
    config = Config().replace(
        gait={"steps": STEPS, "stride_m": stride, "single_support_s": t_ss,
              "double_support_s": t_ds},
        planner={"iamr_mode": mode},
    )  # fmt: skip
    model = load_model()
    try:
        pattern = plan_pattern(config, model=model)
        _, check = multibody_check(pattern, model)
        metrics = simulate(pattern, model=model).metrics()
    except EzrError as exc:
        row.update(error=type(exc).__name__, message=str(exc)[:200])
        return row
    leg = config.robot.leg_length_m
    speed = metrics["mean_speed_mps"]
    clean = (not metrics["fell"]) and metrics["foot_tilt_max_deg"] <= TILT_LIMIT_DEG
    row.update(
        error="",
        message="",
        fell=metrics["fell"],
        foot_tilt_max_deg=metrics["foot_tilt_max_deg"],
        clean=clean,
        speed_mps=speed,
        froude=speed**2 / (config.planner.gravity_mps2 * leg),
        zmp_inside=metrics["zmp_inside_support_ratio"],
        zmp_on_edge=metrics["zmp_on_edge_ratio"],
        torso_roll_pp_deg=metrics["torso_roll_pp_deg"],
        torso_pitch_pp_deg=metrics["torso_pitch_pp_deg"],
        plan_zmp_rms_x_mm=check["rms_x_m"] * 1e3,
        plan_zmp_max_x_mm=check["max_x_m"] * 1e3,
        plan_ds_margin_mm=check["double_support_margin_min_m"] * 1e3,
    )
    return row


def _key(row: dict[str, Any]) -> tuple[str, float, float, float]:
    return (row["mode"], row["stride_m"], row["single_support_s"], row["double_support_s"])


def cell(row: dict[str, Any]) -> str:
    if row["error"]:
        return "reach" if row["error"] == "KinematicsError" else "plan fails"
    if row["fell"]:
        return "falls"
    if not row["clean"]:
        return f"tilts {row['foot_tilt_max_deg']:.0f}°"
    return f"walks {row['speed_mps']:.2f}"


def report(rows: list[dict[str, Any]]) -> str:
    lines = [
        f"# Walkable envelope ({STEPS} steps, open loop, no stabilizer)",
        "",
        "Cells: `walks v` = no fall and no support foot tilting over "
        f"{TILT_LIMIT_DEG:g}° (v: mean speed [m/s]); `tilts N°` = walked but a support foot "
        "tilted N°; `falls`; `reach` = the IK cannot reach the planned motion; "
        "`plan fails` = no plan.",
        "",
    ]
    for mode in MODES:
        lines += [f"## {mode}", "",
                  "| stride [m] | " + " | ".join(f"{s}/{d} s" for s, d in TIMINGS) + " |",
                  "|---|" + "---|" * len(TIMINGS)]  # fmt: skip
        for stride in STRIDES:
            cells = []
            for t_ss, t_ds in TIMINGS:
                key = (mode, stride, t_ss, t_ds)
                match = [r for r in rows if _key(r) == key]
                cells.append(cell(match[0]) if match else "")
            lines.append(f"| {stride:.2f} | " + " | ".join(cells) + " |")
        lines.append("")
    lines += ["## Fastest clean walk per mode", "",
              "| mode | stride [m] | timing [s] | speed [m/s] | Froude | clean walks |",
              "|---|---|---|---|---|---|"]  # fmt: skip
    for mode in MODES:
        clean = [r for r in rows if r["mode"] == mode and not r["error"] and r["clean"]]
        if not clean:
            lines.append(f"| {mode} | - | - | - | - | 0 |")
            continue
        top = max(clean, key=lambda r: r["speed_mps"])
        lines.append(
            f"| {mode} | {top['stride_m']:.2f} | {top['single_support_s']}/"
            f"{top['double_support_s']} | {top['speed_mps']:.3f} | {top['froude']:.4f} | "
            f"{len(clean)} of {len(STRIDES) * len(TIMINGS)} |"
        )
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("out/envelope"))
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    points = [(m, s, t[0], t[1]) for m, s, t in itertools.product(MODES, STRIDES, TIMINGS)]
    with ProcessPoolExecutor(args.workers) as pool:
        rows = list(pool.map(walk, points))
    args.out.mkdir(parents=True, exist_ok=True)
    keys = sorted({k for r in rows for k in r}, key=lambda k: (k not in rows[0], k))
    with open(args.out / "envelope.csv", "w", newline="", encoding="utf-8") as f:
        writer = csv.DictWriter(f, fieldnames=keys)
        writer.writeheader()
        writer.writerows(rows)
    text = report(rows)
    (args.out / "envelope.md").write_text(text, encoding="utf-8")
    print(text)


if __name__ == "__main__":
    main()
