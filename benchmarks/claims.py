"""The paper's claims study, tabulated: torso fluctuation, twist and CoP sweep by IAMR mode.

Run after the sweep::

    ezr sweep --spec examples/claims.toml --out out/claims
    .venv/bin/python benchmarks/claims.py out/claims/results.parquet [--figure PATH]

For every study of ``examples/claims.toml`` and every value of its axis, one row per
stabilizer with, per IAMR mode, the torso's roll and pitch peak to peak over the steady
walk [deg] (``F`` where the walk fell), and below each study the modes' CoP sweep across
the sole and twist. The verdict columns count, per study, the walks where a plan with the
IAMR (``euler``, ``euler_inertia_rate``, ``multibody``) fluctuates the torso less than
the ``zero`` plan of the same conditions (by roll + pitch peak to peak), and where it
fluctuates more; the last table counts, per stabilizer and mode over every condition,
where it rolls, pitches and both less and more than ``zero`` (walks that fell left out).
With ``--figure`` it draws the torso's roll against the soles' contact time constant, open
loop and stabilized.
"""

from __future__ import annotations

import argparse
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow.parquet as pq

MODES = ("zero", "euler", "euler_inertia_rate", "multibody")
IAMR_MODES = MODES[1:]


def _rows(path: Path) -> list[dict[str, Any]]:
    return pq.read_table(path).to_pylist()


def _varied(rows: list[dict[str, Any]], study: str) -> list[str]:
    """The columns the study varies (those whose values differ within it)."""
    mine = [r for r in rows if r["study"] == study]
    skip = {"id", "mode", "stabilizer", "walk_wall_s"}
    keys = [k for k in mine[0] if k.startswith(("perturb.", "gait.", "simulation."))]
    return [k for k in keys if k not in skip and len({repr(r[k]) for r in mine}) > 1]


def _cell(row: dict[str, Any] | None) -> str:
    if row is None or row.get("error"):
        return "—"
    if row["fell"]:
        return f"F {row['fall_time_s']:.1f} s"
    return f"{row['torso_roll_pp_deg']:.2f} / {row['torso_pitch_pp_deg']:.2f}"


def _fluctuation(row: dict[str, Any] | None) -> float | None:
    if row is None or row.get("error") or row["fell"]:
        return None
    return float(row["torso_roll_pp_deg"] + row["torso_pitch_pp_deg"])


def report(rows: list[dict[str, Any]]) -> None:
    studies = list(dict.fromkeys(r["study"] for r in rows))
    for study in studies:
        varied = _varied(rows, study)
        groups: dict[tuple, dict[str, dict[str, Any]]] = defaultdict(dict)
        for r in rows:
            if r["study"] == study:
                groups[(*(r[k] for k in varied), r["stabilizer"])][r["mode"]] = r
        print(f"\n### {study}: torso roll / pitch peak to peak [deg] ({', '.join(varied)})\n")
        print(f"| {' | '.join(varied)} | stabilizer | " + " | ".join(MODES) + " | CoP sweep "
              "across the sole [mm] | twist [deg] |")  # fmt: skip
        print("|" + "---|" * (len(varied) + 3 + len(MODES)))
        better = worse = 0
        for key, by_mode in groups.items():
            sweep = " / ".join(
                "—" if (r := by_mode.get(m)) is None or r["cop_sweep_lateral_m"] is None
                else f"{r['cop_sweep_lateral_m'] * 1e3:.0f}" for m in MODES
            )  # fmt: skip
            twist = " / ".join(
                "—" if (r := by_mode.get(m)) is None or r.get("error") or r["fell"]
                else f"{r['torso_twist_pp_deg']:.2f}" for m in MODES
            )  # fmt: skip
            values = [str(v) for v in key]
            cells = [_cell(by_mode.get(m)) for m in MODES]
            print(f"| {' | '.join(values)} | {' | '.join(cells)} | {sweep} | {twist} |")
            zero = _fluctuation(by_mode.get("zero"))
            for m in IAMR_MODES:
                f = _fluctuation(by_mode.get(m))
                if zero is not None and f is not None:
                    better += f < zero
                    worse += f > zero
                elif zero is None and f is not None:
                    better += 1  # the zero walk fell, this one did not
                elif zero is not None and by_mode.get(m) is not None and by_mode[m]["fell"]:
                    worse += 1
        print(f"\nIAMR plans against zero ({study}): {better} fluctuate less, {worse} more.")


def verdicts(rows: list[dict[str, Any]]) -> None:
    """Per stabilizer and IAMR mode: in how many conditions it rolls, pitches less than zero."""
    conditions: dict[tuple, dict[str, dict[str, Any]]] = defaultdict(dict)
    for r in rows:
        varied = tuple((k, repr(v)) for k, v in r.items()
                       if k.startswith(("perturb.", "gait.", "simulation.")))  # fmt: skip
        conditions[(r["study"], varied, r["stabilizer"])][r["mode"]] = r
    print("\n### Against `zero`, over every condition of every study (walks that fell left out)\n")
    print("| stabilizer | mode | conditions | roll less / more | pitch less / more | "
          "roll + pitch less / more |\n|---|---|---|---|---|---|")  # fmt: skip
    for stabilizer in ("none", "dcm"):
        for mode in IAMR_MODES:
            counts = np.zeros((3, 2), dtype=int)
            n = 0
            for (_, _, stab), by_mode in conditions.items():
                zero, other = by_mode.get("zero"), by_mode.get(mode)
                if stab != stabilizer or _fluctuation(zero) is None or _fluctuation(other) is None:
                    continue
                n += 1
                for i, key in enumerate(("torso_roll_pp_deg", "torso_pitch_pp_deg")):
                    counts[i] += (other[key] < zero[key], other[key] > zero[key])
                f, z = _fluctuation(other), _fluctuation(zero)
                counts[2] += (f < z, f > z)
            cells = " | ".join(f"{a} / {b}" for a, b in counts)
            print(f"| {stabilizer} | {mode} | {n} | {cells} |")


def figure(rows: list[dict[str, Any]], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sole = [r for r in rows if r["study"] == "sole" and not r.get("error")]
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.6), sharey=True)
    for ax, stabilizer in zip(axes, ("none", "dcm"), strict=True):
        for mode, marker in zip(MODES, "osd^", strict=True):
            mine = sorted((r["perturb.sole_timeconst_s"] or 0.02, r) for r in sole
                          if r["mode"] == mode and r["stabilizer"] == stabilizer)  # fmt: skip
            x = [tc for tc, _ in mine]
            y = [r["torso_roll_pp_deg"] for _, r in mine]
            ax.plot(x, y, marker=marker, label=mode, ms=4)
            fell = [(tc, r["torso_roll_pp_deg"]) for tc, r in mine if r["fell"]]
            if fell:
                ax.plot(*zip(*fell, strict=True), "kx", ms=8)
        ax.axhline(12.0, color="0.5", ls="--", lw=0.8)
        ax.set_title("open loop" if stabilizer == "none" else "DCM stabilizer")
        ax.set_xlabel("soles' contact time constant [s] (scene 0.02)")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("torso roll peak to peak [deg]")
    axes[0].text(0.021, 11.2, "the paper's ±6°", fontsize=8, color="0.4")
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("results", type=Path, help="the sweep's results.parquet")
    parser.add_argument("--figure", type=Path, help="write the sole study's figure here (PNG)")
    args = parser.parse_args()
    rows = _rows(args.results)
    report(rows)
    verdicts(rows)
    if args.figure is not None:
        figure(rows, args.figure)
        print(f"\nwrote {args.figure}")


if __name__ == "__main__":
    main()
