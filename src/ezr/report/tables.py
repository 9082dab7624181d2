"""The main metrics of walks as a table, one column per walk (``ezr compare``, ``ezr demo``)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from ezr.params import Config

__all__ = ["PLAN_ROWS", "SUMMARY_ROWS", "comparison_md", "format_table"]

#: The figures of merit shown by :func:`format_table`: key, label, unit, scale, format.
SUMMARY_ROWS: tuple[tuple[str, str, str, float, str], ...] = (
    ("fell", "fell", "", 1.0, ""),
    ("time_walked_s", "time walked", "s", 1.0, ".2f"),
    ("distance_m", "distance (CoM x)", "m", 1.0, ".3f"),
    ("mean_speed_mps", "mean speed", "m/s", 1.0, ".3f"),
    ("steady_speed_mps", "steady speed (steps 3 to n-2)", "m/s", 1.0, ".3f"),
    ("froude", "Froude number v²/(gL), steady", "", 1.0, ".4f"),
    ("zmp_inside_support_ratio", "ZMP inside support polygon", "%", 100.0, ".1f"),
    ("zmp_on_edge_ratio", "ZMP on polygon edge (tipping)", "%", 100.0, ".1f"),
    ("zmp_min_margin_m", "ZMP min margin", "mm", 1000.0, ".1f"),
    ("swing_contact_ratio", "swing foot on the floor", "%", 100.0, ".1f"),
    ("torso_roll_pp_deg", "torso roll p-p (steady)", "deg", 1.0, ".2f"),
    ("torso_pitch_pp_deg", "torso pitch p-p (steady)", "deg", 1.0, ".2f"),
    ("torso_roll_max_deg", "torso |roll| max", "deg", 1.0, ".2f"),
    ("torso_pitch_max_deg", "torso |pitch| max", "deg", 1.0, ".2f"),
    ("torso_yaw_max_deg", "torso |yaw| max (heading)", "deg", 1.0, ".1f"),
    ("com_rms_error_m", "CoM RMS error (horizontal)", "mm", 1000.0, ".1f"),
    ("slip_max_m", "max foot slip", "mm", 1000.0, ".1f"),
    ("foot_tilt_max_deg", "support foot tilt max", "deg", 1.0, ".2f"),
    ("airborne_s", "both feet off the floor", "ms", 1000.0, ".0f"),
    ("normal_force_peak_ratio", "floor normal force peak", "× weight", 1.0, ".2f"),
)

#: Rows of :func:`format_table` from the plan's multibody check: key, label, axis.
PLAN_ROWS: tuple[tuple[str, str, int], ...] = (
    ("rms_x_m", "plan: multibody ZMP error RMS x [mm]", 0),
    ("rms_y_m", "plan: multibody ZMP error RMS y [mm]", 0),
    ("max_x_m", "plan: multibody ZMP error max x [mm]", 0),
    ("double_support_margin_min_m", "plan: double-support ZMP margin [mm]", 0),
    ("iamr_correlation", "plan: IAMR vs robot L̇x, correlation", 0),
    ("iamr_correlation", "plan: IAMR vs robot L̇y, correlation", 1),
)


def _cell(value: Any, scale: float, fmt: str) -> str:
    if value is None:
        return "n/a"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, int | float):
        return format(float(value) * scale, fmt) if fmt else str(value)
    return str(value)


def format_table(
    metrics_by_mode: Mapping[str, Mapping[str, Any]], *, markdown: bool = False
) -> str:
    """A table of the main metrics, one column per IAMR mode.

    Args:
        metrics_by_mode: ``{mode: SimulationResult.metrics()}``.
        markdown: a Markdown table instead of aligned plain text.

    Returns:
        The table, without a trailing newline.
    """
    modes = list(metrics_by_mode)
    header = ["metric", *modes]
    rows = []
    for key, label, unit, scale, fmt in SUMMARY_ROWS:
        name = f"{label} [{unit}]" if unit else label
        cells = [_cell(metrics_by_mode[m].get(key), scale, fmt) for m in modes]
        if key == "fell":
            cells = [
                c + (f" (t={metrics_by_mode[m]['fall_time_s']:.2f} s)" if c == "yes" else "")
                for c, m in zip(cells, modes, strict=True)
            ]
        rows.append([name, *cells])
    for key, label, axis in PLAN_ROWS:
        cells = []
        for m in modes:
            value = metrics_by_mode[m].get("multibody_zmp", {}).get(key)
            if isinstance(value, list):
                value = value[axis]
            if value is None:
                cells.append("n/a")
            elif key.endswith("_m"):
                cells.append(f"{value * 1000:.2f}")
            else:
                cells.append(f"{value:+.3f}")
        if any(c != "n/a" for c in cells):
            rows.append([label, *cells])
    rows.append(["stabilizer", *(metrics_by_mode[m].get("stabilizer") or "none" for m in modes)])
    rows.append(["profile", *(str(metrics_by_mode[m].get("profile", "ideal")) for m in modes)])
    rows.append(["steps", *(_cell(metrics_by_mode[m].get("steps"), 1.0, "") for m in modes)])
    if markdown:
        lines = [
            "| " + " | ".join(header) + " |",
            "|" + "|".join(["---"] + [":-:"] * len(modes)) + "|",
        ]
        lines += ["| " + " | ".join(r) + " |" for r in rows]
        return "\n".join(lines)
    widths = [max(len(r[i]) for r in [header, *rows]) for i in range(len(header))]
    fmt_row = "  ".join(
        f"{{:<{widths[0]}}}" if i == 0 else f"{{:>{w}}}" for i, w in enumerate(widths)
    )
    lines = [fmt_row.format(*header), "  ".join("-" * w for w in widths)]
    lines += [fmt_row.format(*r) for r in rows]
    return "\n".join(lines)


def comparison_md(metrics: Mapping[str, Mapping[str, Any]], config: Config) -> str:
    """``ezr compare``'s ``comparison.md``: the walk, the table and how to read it."""
    from ezr.provenance import source_line
    from ezr.robots.registry import open_loop_note

    gait = config.gait
    fell = [m for m, v in metrics.items() if v.get("fell")]
    lines = [
        "# Closed-loop comparison of IAMR modes",
        "",
        f"Measured by {source_line()}.",
        "",
        f"Straight walk of {gait.steps} steps, stride {gait.stride_m} m, single support "
        f"{gait.single_support_s} s, double support {gait.double_support_s} s, ZMP reference "
        f"({gait.zmp_x_m}, ±{gait.zmp_y_m}) m from the sole center; MuJoCo, 1 ms physics and "
        "control, position servos tracking the pattern's joint angles, simulation profile "
        f"'{config.simulation.profile}' (seed {config.simulation.seed}). The modes run with "
        f"stabilizer '{config.stabilizer.type}'; a '+dcm' column is the same plan with the "
        "DCM stabilizer (gains in its metrics.json). Everything but the IAMR mode and the "
        "stabilizer is equal.",
        "",
        format_table(metrics, markdown=True),
        "",
        "Peak-to-peak torso angles are taken from the start of the 2nd single support to "
        "the end of the second-to-last (or over what was walked before a fall). The ZMP "
        "ratios count single-support samples; 'on edge' means within 1 mm of the support "
        "polygon's edge, where the foot rotates about that edge.",
        "",
    ]
    if fell:
        lines += [f"**The robot fell in mode(s): {', '.join(fell)}.**", ""]
        note = open_loop_note(config.robot.name, config.stabilizer.type)
        lines += [f"Why: {note}.", ""] if note else []
    lines += [
        "The `plan:` rows are the planned motion's own multibody ZMP (MuJoCo inverse "
        "dynamics of the joint pattern) against its reference in single support, the "
        "smallest margin of that ZMP inside both feet in double support, and how well the "
        "planner's IAMR correlates with the robot's true centroidal L̇ (n/a: the planner "
        "has none).",
        "",
        "Figures: `torso_compare.png`, `iamr_compare.png` (planner IAMR against the "
        "robot's L̇), `steps.png` (torso roll and lateral CoP over the steady steps), and "
        "per mode `<mode>/grf.png`, `torso.png`, `com.png`, `zmp.png`.",
        "",
    ]
    return "\n".join(lines)
