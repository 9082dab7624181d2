"""The "walk anywhere" targets: the example walks on each robot, and heading after a push.

Run: ``.venv/bin/python benchmarks/walks.py [--robots mari3 talos g1] [--walks arc sidestep]
[--cases ideal hardware open-loop heading commands] [--heading] [--figures DIR]``.
Every walk is one :func:`ezr.walk.run` of ``examples/walks/<walk>.toml`` on the robot's own defaults
(:func:`ezr.robots.config`: its gait and step limits), ``multibody`` plan:

1. ``ideal``: DCM stabilizer, ideal profile, on each robot;
2. ``hardware``: DCM stabilizer, hardware profile (seed 0), on each robot;
3. ``open-loop``: no stabilizer, ideal profile, the arc and the turn in place, MARI-3
   (a walk that cannot be planned is a row with its error);

then ``heading`` (or ``--heading`` alone): the default straight walk, 6 steps, DCM,
hardware profile, a forward push on the torso at mid single support of the middle step,
seeds 0-4, with heading keeping (``heading_max_rad`` 0.35) and without (0); and
``commands``: ``examples/commands/forward_turn_side.toml`` walked by
:func:`ezr.walk.run_commands` (each robot, ``multibody`` + DCM, ideal and hardware
profiles), replanned at every touch-down.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import Any

from ezr import robots, walk
from ezr.config_file import load_config
from ezr.errors import EzrError
from ezr.params import Config
from ezr.provenance import print_provenance
from ezr.sim.perturb import Perturbation

WALKS = ("arc", "turn_in_place", "sidestep", "backward", "s_curve")
CASES = ("ideal", "hardware", "open-loop", "heading", "commands")
COMMANDS = Path(__file__).resolve().parent.parent / "examples" / "commands"
EXAMPLES = Path(__file__).resolve().parent.parent / "examples" / "walks"
# (metric, column, scale, format)
KEYS = (
    ("zmp_inside_support_ratio", "inside %", 100.0, ".1f"),
    ("zmp_on_edge_ratio", "edge %", 100.0, ".1f"),
    ("foot_tilt_max_deg", "tilt deg", 1.0, ".2f"),
    ("footstep_error_rms_m", "step RMS mm", 1000.0, ".1f"),
    ("footstep_adjusted_error_rms_m", "adj. step RMS mm", 1000.0, ".1f"),
    ("footstep_yaw_error_max_deg", "step yaw max deg", 1.0, ".2f"),
    ("heading_error_final_deg", "final heading deg", 1.0, ".2f"),
)
# The DCM stabilizer's targets on the ideal profile: (metric, bound, label, scale, unit).
IDEAL_MAX = (
    ("zmp_on_edge_ratio", 0.01, "edge", 100.0, " %"),
    ("foot_tilt_max_deg", 2.0, "tilt", 1.0, "°"),
    ("footstep_error_rms_m", 0.010, "step RMS", 1000.0, " mm"),
    ("footstep_yaw_error_max_deg", 2.0, "step yaw", 1.0, "°"),
    ("abs_heading_deg", 2.0, "heading", 1.0, "°"),
    ("plan_rms_m", 0.0005, "plan RMS", 1000.0, " mm"),
)
PUSH_TARGETS_DEG = {200.0: 5.0, 240.0: 10.0}
HEADING_MAX_RAD = (0.0, 0.35)
SEEDS = range(5)
#: Where the MARI-3 ideal walks' and the hardware command walk's top views go (--figures).
FIGURES: Path | None = None


def walk_config(robot: str, name: str, case: str) -> Config:
    """The example walk ``name`` on ``robot``'s defaults, for ``case``."""
    config = load_config(EXAMPLES / f"{name}.toml", base=robots.config(robot))
    profile = "hardware" if case == "hardware" else "ideal"
    stabilizer = "none" if case == "open-loop" else "dcm"
    return config.replace(
        planner={"iamr_mode": "multibody"},
        stabilizer={"type": stabilizer},
        simulation={"profile": profile, "seed": 0},
    )


def misses(case: str, m: dict[str, Any]) -> list[str]:
    """The targets of ``case`` that the walk's metrics ``m`` miss, each with its value."""
    out = [f"fell at {m['fall_time_s']:.2f} s"] if m["fell"] else []
    inside = m["zmp_inside_support_ratio"]
    floor = {"ideal": 0.99, "hardware": 0.98}.get(case)
    if floor is not None and inside < floor:
        out.append(f"inside {inside * 100:.1f} %")
    if case != "ideal":
        return out
    for key, bound, label, scale, unit in IDEAL_MAX:
        value = m.get(key)
        if value is None or value > bound:
            shown = "n/a" if value is None else format(value * scale, ".2f") + unit
            out.append(f"{label} {shown}")
    return out


def _cell(value: Any, scale: float, fmt: str) -> str:
    return "n/a" if value is None else format(value * scale, fmt)


def row(case: str, robot: str, name: str) -> str:
    """One walk's table row; an :class:`EzrError` becomes a row with its message."""
    label = f"| {case} | {robot} | {name} |"
    try:
        done = walk.run(walk_config(robot, name, case))
        m = done.metrics
        if FIGURES is not None and case == "ideal" and robot == "mari3":
            from ezr.report.footstep_plots import plot_footsteps

            plot_footsteps(done.result, FIGURES / f"{name}.png")
    except EzrError as exc:
        message = str(exc).replace("|", "/").replace("\n", " ")[:80]
        return f"{label} error: {message} |" + " |" * (len(KEYS) + 3)
    check = m["multibody_zmp"]
    m["plan_rms_m"] = math.hypot(check["rms_x_m"], check["rms_y_m"])
    m["abs_heading_deg"] = abs(m["heading_error_final_deg"])
    fell = f"yes ({m['fall_time_s']:.2f} s)" if m["fell"] else "no"
    cells = [fell] + [_cell(m.get(key), scale, fmt) for key, _, scale, fmt in KEYS]
    cells.append(f"{m['plan_rms_m'] * 1e3:.3f}")
    cells.append(_cell(check.get("yaw_friction_margin"), 1.0, ".2f"))
    missed = misses(case, m)
    cells.append("yes" if not missed else "no: " + ", ".join(missed))
    return f"{label} " + " | ".join(cells) + " |"


def walk_table(cases: list[str], robot_names: list[str], walks: list[str]) -> None:
    """An example walks' table: one row per case in ``cases``, robot and walk."""
    columns = ["case", "robot", "walk", "fell", *(name for _, name, _, _ in KEYS)]
    columns += ["plan RMS mm", "yaw friction margin", "meets targets"]
    print("| " + " | ".join(columns) + " |")
    print("|---" * len(columns) + "|")
    for case in cases:
        names = [r for r in robot_names if case != "open-loop" or r == "mari3"]
        chosen = [w for w in walks if case != "open-loop" or w in ("arc", "turn_in_place")]
        for robot in names:
            for name in chosen:
                print(row(case, robot, name), flush=True)


def push_walk(force_n: float, heading_max_rad: float, seed: int) -> dict[str, Any]:
    """The metrics of the 6-step straight walk pushed forward by ``force_n`` [N]."""
    config = Config().replace(
        gait={"steps": 6},
        planner={"iamr_mode": "multibody"},
        stabilizer={"type": "dcm", "heading_max_rad": heading_max_rad},
        simulation={"profile": "hardware", "seed": seed},
    )
    push = Perturbation(push_force_n=force_n, push_direction_deg=0.0)
    return walk.run(config, perturb=push).metrics


def heading_table() -> None:
    """Falls and final heading after a forward push, with and without heading keeping."""
    seeds = " | ".join(f"seed {s}" for s in SEEDS)
    print(f"| push N | heading_max_rad | falls | {seeds} | max standing | torso yaw max deg "
          "| target |")  # fmt: skip
    print("|---" * (6 + len(SEEDS)) + "|")
    for force, bound in PUSH_TARGETS_DEG.items():
        for h in HEADING_MAX_RAD:
            cells, standing, yaw = [], [], []
            for seed in SEEDS:
                try:
                    m = push_walk(force, h, seed)
                except EzrError as exc:
                    cells.append(f"error: {str(exc)[:40]}")
                    continue
                heading = abs(m["heading_error_final_deg"])
                cells.append(f"{heading:.2f}" + (" (fell)" if m["fell"] else ""))
                if not m["fell"]:
                    standing.append(heading)
                    yaw.append(m["torso_yaw_max_deg"])
            falls = sum("fell" in c or "error" in c for c in cells)
            worst = max(standing) if standing else None
            met = worst is not None and worst <= bound
            print(
                f"| {force:g} | {h:g} | {falls}/{len(SEEDS)} | " + " | ".join(cells)
                + f" | {_cell(worst, 1.0, '.2f')} | {_cell(max(yaw, default=None), 1.0, '.2f')}"
                + f" | {'yes' if met else 'no'} (≤ {bound:g}°) |",
                flush=True,
            )  # fmt: skip


def commands_table(robot_names: list[str]) -> None:
    """The command schedule walked with online replanning, ideal and hardware profiles."""
    from ezr.control.commands import read_commands

    commands = read_commands(COMMANDS / "forward_turn_side.toml")
    print(
        "| robot | profile | fell | inside % | edge % | path travelled / commanded m "
        "| path error % | final heading error deg | replans | replan mean / max ms "
        "| failed replans |"
    )
    print("|---" * 11 + "|")  # fmt: skip
    for robot, profile in ((r, p) for r in robot_names for p in ("ideal", "hardware")):
        config = robots.config(robot).replace(
            planner={"iamr_mode": "multibody"}, stabilizer={"type": "dcm"},
            simulation={"profile": profile, "seed": 0},
        )  # fmt: skip
        done = walk.run_commands(config, commands)
        if FIGURES is not None and profile == "hardware" and robot == "mari3":
            from ezr.report.footstep_plots import plot_footsteps

            plot_footsteps(done.result, FIGURES / "commands.png")
        m, track = done.result.metrics(), done.result.meta["commands"]
        costs = [1000.0 * c for c in done.result.meta["replan_costs_s"]]
        print(f"| {robot} | {profile} | {'yes' if m['fell'] else 'no'} | "
              f"{100 * m['zmp_inside_support_ratio']:.1f} | {100 * m['zmp_on_edge_ratio']:.1f} | "
              f"{track['travelled_path_m']:.3f} / {track['commanded_path_m']:.3f} | "
              f"{100 * track['path_error_ratio']:.1f} | {track['heading_error_deg']:.2f} | "
              f"{len(costs)} | {sum(costs) / len(costs):.0f} / {max(costs):.0f} | "
              f"{len(done.result.meta['replan_failures'])} |", flush=True)  # fmt: skip


def main() -> None:
    print_provenance()
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robots", nargs="+", default=["mari3", "talos", "g1"])
    parser.add_argument("--walks", nargs="+", choices=WALKS, default=list(WALKS))
    parser.add_argument("--cases", nargs="+", choices=CASES, default=list(CASES))
    parser.add_argument("--heading", action="store_true", help="only the push/heading study")
    parser.add_argument("--figures", type=Path, metavar="DIR",
                        help="write the top views of MARI-3's ideal walks and of the hardware "
                        "command walk here (the documentation's: docs/figures/walks)")  # fmt: skip
    args = parser.parse_args()
    global FIGURES
    FIGURES = args.figures
    if FIGURES is not None:
        FIGURES.mkdir(parents=True, exist_ok=True)
    cases = ["heading"] if args.heading else args.cases
    mari3_talos = [case for case in ("ideal", "hardware", "open-loop") if case in cases]
    if mari3_talos:
        walk_table(mari3_talos, args.robots, args.walks)
        print()
    if "heading" in cases:
        heading_table()
        print()
    if "commands" in cases:
        commands_table(args.robots)


if __name__ == "__main__":
    main()
