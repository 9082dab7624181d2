"""Writing a pattern's files and printing its summary."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ezr.io import staged_directory
from ezr.pattern import SUPPORT_DOUBLE, Pattern

__all__ = ["pattern_summary", "write_pattern_outputs"]


def write_pattern_outputs(pattern: Pattern, out_dir: str | Path) -> list[Path]:
    """Write ``pattern.npz``, ``pattern.csv`` and the pattern figures into ``out_dir``.

    Returns:
        The paths written, in ``out_dir``.
    """
    from ezr import plots

    out = Path(out_dir)
    names = ["pattern.npz", "pattern.csv", "pattern_xy.png", "pattern_time.png"]
    with staged_directory(out) as stage:
        pattern.save(stage / names[0])
        pattern.save_csv(stage / names[1])
        plots.plot_pattern_xy(pattern, stage / names[2])
        plots.plot_pattern_timeseries(pattern, stage / names[3])
    return [out / n for n in names]


def pattern_summary(pattern: Pattern) -> str:
    """A few lines describing the walk: mode, steps, duration, distance, ZMP range."""
    meta = pattern.meta
    gait = meta["config"]["gait"]
    distance = float(pattern.com_pos[-1, 0] - pattern.com_pos[0, 0])
    single = pattern.support != SUPPORT_DOUBLE
    duration = float(pattern.t[-1])
    lines = [
        f"EZR pattern: IAMR mode '{meta['iamr_mode']}', {meta['steps']} steps, "
        f"stride {gait['stride_m']:.3f} m, {duration:.2f} s, {distance:.3f} m "
        f"({distance / duration:.3f} m/s mean)",
        f"  {len(pattern)} samples at dt = {meta['dt'] * 1e3:g} ms; mass {meta['mass']:.2f} kg, "
        f"CoM height {meta['com_height']:.4f} m",
        f"  peak |IAMR| in single support: L̇x {np.abs(pattern.iamr[single, 0]).max():.3f} N·m, "
        f"L̇y {np.abs(pattern.iamr[single, 1]).max():.3f} N·m",
    ]
    return "\n".join(lines)
