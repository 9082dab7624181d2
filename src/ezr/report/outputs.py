"""Writing a pattern's files and printing its summary."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ezr.io import staged_directory, write_json
from ezr.pattern import SUPPORT_DOUBLE, Pattern
from ezr.report.side_by_side import Job, write_side_by_side

__all__ = ["multibody_table", "pattern_summary", "write_pattern_outputs"]

#: Frames in the snapshot strip of a walk.
SNAPSHOTS = 10


def _snapshots(pattern: Pattern, path: Path) -> None:
    from ezr.report.render import render_poses, save_snapshot_strip
    from ezr.robots.model import load_model

    assert pattern.q is not None and pattern.base_pos is not None
    assert pattern.base_quat is not None
    # Standing, then lift-off, mid-swing and touch-down of the first steps, then the end.
    singles = [ph for ph in pattern.phases if ph["kind"] == "single"]
    times = [0.0]
    for ph in singles:
        times += [ph["t_start"], 0.5 * (ph["t_start"] + ph["t_end"])]
    times = [*sorted(times)[: SNAPSHOTS - 2], singles[-1]["t_end"], float(pattern.t[-1])]
    idx = np.searchsorted(pattern.t, np.array(times) - 1e-9).clip(0, len(pattern) - 1)
    qpos = np.hstack([pattern.base_pos, pattern.base_quat, pattern.q])[idx]
    images = render_poses(load_model(robot=pattern.robot), qpos, shadows=False)
    title = f"Planned walk (kinematic replay), IAMR mode '{pattern.meta['iamr_mode']}'"
    save_snapshot_strip(images, pattern.t[idx].tolist(), path, title)


def write_pattern_outputs(
    pattern: Pattern, out_dir: str | Path, metrics: dict[str, Any] | None = None
) -> list[Path]:
    """Write ``pattern.npz``, ``pattern.csv``, the figures and ``metrics.json``.

    The joint figures and the snapshot strip are written when the pattern has joint
    angles; the multibody figure when it carries the multibody arrays.

    Returns:
        The paths written, in ``out_dir``.
    """
    from ezr.report import plots

    out = Path(out_dir)
    written: list[str] = []
    with staged_directory(out) as stage:

        def put(name: str) -> Path:
            written.append(name)
            return stage / name

        pattern.save(put("pattern.npz"))
        pattern.save_csv(put("pattern.csv"))
        # The snapshots (MuJoCo) and two figures here, the others in a worker beside.
        here: list[Job] = [(plots.plot_pattern_xy, (pattern, put("pattern_xy.png")))]
        beside: list[Job] = [(plots.plot_pattern_timeseries, (pattern, put("pattern_time.png")))]
        if pattern.q is not None:
            here += [(_snapshots, (pattern, put("snapshots.png"))),
                     (plots.plot_joints, (pattern, put("joints.png")))]  # fmt: skip
        if "multibody_zmp" in pattern.extra:
            beside.append((plots.plot_multibody_zmp, (pattern, put("multibody_zmp.png"))))
        write_side_by_side(here, beside)
        if metrics is not None:
            write_json(put("metrics.json"), metrics)
    return [out / n for n in written]


def pattern_summary(pattern: Pattern) -> str:
    """A few lines describing the walk: mode, steps, duration, distance, IAMR range."""
    meta = pattern.meta
    gait = pattern.config.gait
    distance = float(pattern.com_pos[-1, 0] - pattern.com_pos[0, 0])
    single = pattern.support != SUPPORT_DOUBLE
    duration = float(pattern.t[-1])
    lines = [
        f"EZR pattern: IAMR mode '{meta['iamr_mode']}', {meta['steps']} steps, "
        f"stride {gait.stride_m:.3f} m, {duration:.2f} s, {distance:.3f} m "
        f"({distance / duration:.3f} m/s mean)",
        f"  {len(pattern)} samples at dt = {meta['dt'] * 1e3:g} ms; mass {meta['mass']:.2f} kg, "
        f"CoM height {meta['com_height']:.4f} m",
        f"  peak |IAMR| in single support: L̇x {np.abs(pattern.iamr[single, 0]).max():.3f} N·m, "
        f"L̇y {np.abs(pattern.iamr[single, 1]).max():.3f} N·m",
    ]
    return "\n".join(lines)


def multibody_table(results: dict[str, dict[str, Any]]) -> str:
    """A text table of the multibody ZMP error per IAMR mode (single support) [mm]."""
    lines = [
        "  multibody ZMP vs reference, single support [mm]; its margin inside both feet in "
        "double support [mm]:",
        f"    {'IAMR mode':<20}{'RMS x':>8}{'RMS y':>8}{'max x':>8}{'max y':>8}"
        f"{'DS margin':>11}{'passes':>8}",
    ]
    for mode, m in results.items():
        passes = m.get("iterations")
        lines.append(
            f"    {mode:<20}{m['rms_x_m'] * 1e3:8.2f}{m['rms_y_m'] * 1e3:8.2f}"
            f"{m['max_x_m'] * 1e3:8.2f}{m['max_y_m'] * 1e3:8.2f}"
            f"{m['double_support_margin_min_m'] * 1e3:11.1f}"
            f"{'' if passes is None else passes:>8}"
        )
    return "\n".join(lines)
