"""The sagittal-lateral interference through the IAMR, measured along planned walks.

Run: ``.venv/bin/python benchmarks/coupling.py [--figure PATH]``. For the default walk,
the fast walk (``examples/fast.toml``) and two turning walks (``examples/walks/arc.toml``,
``turn_in_place.toml``), each planned in every IAMR mode, it evaluates the one-body IAMR
of the plan's CoM motion in Cartesian form split by plane (:mod:`ezr.planning.coupling`)
and prints, per walk and mode, the RMS and largest ZMP shift the other plane's motion
puts into each ZMP (the *interference*: what a planner that writes each plane's ZMP
equation with its own motion's IAMR only gets wrong), beside the whole IAMR's shift of
the same ZMP. The IAMR is the one-body model's: the plan's own in ``euler`` and
``euler_inertia_rate``, ``euler``'s evaluated on the plan's motion for ``zero`` and
``multibody``. With ``--figure`` it draws the fast walk's lateral ZMP shift by part.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

import ezr
from ezr.config_file import load_config
from ezr.planning.coupling import PARTS, coupling
from ezr.provenance import print_provenance

ROOT = Path(__file__).resolve().parents[1]
WALKS = {
    "default (0.08 m, 0.4/0.2 s)": ezr.Config().replace(gait={"steps": 10}),
    "fast (examples/fast.toml)": load_config(ROOT / "examples/fast.toml").replace(
        gait={"steps": 10}
    ),
    "arc (examples/walks)": load_config(ROOT / "examples/walks/arc.toml"),
    "turn in place (examples/walks)": load_config(ROOT / "examples/walks/turn_in_place.toml"),
}
MODES = ("euler", "euler_inertia_rate", "zero", "multibody")


def table() -> dict[str, object]:
    print("| walk | mode | lateral ZMP from sagittal motion, RMS / max [mm] | whole IAMR's "
          "lateral shift, RMS [mm] | sagittal ZMP from lateral motion, RMS / max [mm] | "
          "whole IAMR's sagittal shift, RMS [mm] |")  # fmt: skip
    print("|---|---|---|---|---|---|")
    fast = None
    for walk, config in WALKS.items():
        for mode in MODES:
            pattern = ezr.plan(config.replace(planner={"iamr_mode": mode}))
            split = coupling(pattern)
            s = {k: v * 1e3 for k, v in split.summary().items()}
            print(f"| {walk} | {mode} | {s['y_interference_rms_m']:.2f} / "
                  f"{s['y_interference_max_m']:.2f} | {s['y_iamr_rms_m']:.1f} | "
                  f"{s['x_interference_rms_m']:.2f} / {s['x_interference_max_m']:.2f} | "
                  f"{s['x_iamr_rms_m']:.1f} |")  # fmt: skip
            if walk.startswith("fast") and mode == "euler":
                fast = split
    return {"fast": fast}


def figure(split, path: Path) -> None:  # type: ignore[no-untyped-def]
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = split.t
    window = (t > 1.0) & (t < 3.0)
    fig, axes = plt.subplots(2, 1, figsize=(8, 5.5), sharex=True)
    for ax, axis, title in ((axes[0], 1, "lateral ZMP"), (axes[1], 0, "sagittal ZMP")):
        for part, style in zip(PARTS[:3], ("-", "--", ":"), strict=True):
            ax.plot(t[window], split.zmp_shift(part)[window, axis] * 1e3, style, label=part)
        ax.plot(t[window], split.zmp_shift("total")[window, axis] * 1e3, "k", lw=0.8,
                label="whole IAMR")  # fmt: skip
        ax.set_ylabel(f"{title} shift [mm]")
        ax.grid(alpha=0.3)
    fig.suptitle("examples/fast.toml (euler): the IAMR's ZMP shift by the motion it carries")
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, ncols=4, fontsize=8, loc="upper center", bbox_to_anchor=(0.5, 0.95))
    axes[1].set_xlabel("t [s] (gaps: double support)")
    fig.tight_layout(rect=(0, 0, 1, 0.92))
    fig.savefig(path, dpi=110)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--figure", type=Path, help="write the fast walk's figure here (PNG)")
    args = parser.parse_args()
    print_provenance()
    got = table()
    if args.figure is not None:
        figure(got["fast"], args.figure)
        print(f"wrote {args.figure}")


if __name__ == "__main__":
    np.set_printoptions(precision=3)
    main()
