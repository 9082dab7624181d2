"""Writing a pattern's files and printing its summary."""

from __future__ import annotations

import contextlib
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ezr.io import staged_directory, write_json
from ezr.pattern import SUPPORT_DOUBLE, Pattern
from ezr.report.side_by_side import FigureWorker

__all__ = ["PatternFiles", "multibody_table", "pattern_summary", "write_pattern_outputs"]

#: Frames in the snapshot strip of a walk.
SNAPSHOTS = 10
#: The snapshot frames' width and height [px], as shown in the strip.
SNAPSHOT_PX = (160, 200)


def _snapshot_frames(pattern: Pattern) -> tuple[list[NDArray[np.uint8]], list[float]]:
    """The snapshot strip's frames (MuJoCo) and their times [s]."""
    from ezr.report.render import render_poses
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
    width, height = SNAPSHOT_PX
    images = render_poses(load_model(robot=pattern.robot), qpos, width=width, height=height,
                          shadows=False)  # fmt: skip
    return images, pattern.t[idx].tolist()


class PatternFiles:
    """A pattern's output folder, its files written as their inputs are ready.

    The figures of the plan go to ``worker`` as soon as the plan exists
    (:meth:`planned`), the multibody figure, data files and snapshots once its check is
    done (:meth:`checked`); the folder appears only when every file is written (a
    failure leaves it as it was, :func:`ezr.io.staged_directory`). With ``staged=False``
    the files go straight into ``out_dir`` (a folder the caller stages) and the figures
    are left queued in ``worker`` (the caller waits for them). With ``figures=False``
    only the data files and the metrics are written (no figures, no snapshots).
    """

    def __init__(
        self, out_dir: str | Path, worker: FigureWorker, staged: bool = True, figures: bool = True
    ) -> None:
        self._out = Path(out_dir)
        self._worker = worker
        self._figures = figures
        self._written: list[str] = []
        self._staging = staged_directory(self._out) if staged else None
        self._stage = self._out

    def __enter__(self) -> PatternFiles:
        if self._staging is None:
            self._out.mkdir(parents=True, exist_ok=True)
        else:
            self._stage = self._staging.__enter__()
        return self

    def __exit__(self, *exc: Any) -> None:
        if self._staging is None:
            return
        if exc[0] is None:
            try:
                self._worker.wait()  # a figure's exception is raised here
            except BaseException as error:
                self._worker.close()
                self._staging.__exit__(type(error), error, error.__traceback__)
                raise
        else:
            self._worker.close()  # nothing more written into the stage
        self._staging.__exit__(*exc)

    @property
    def paths(self) -> list[Path]:
        """The files written, in the output folder."""
        return [self._out / name for name in self._written]

    def _put(self, name: str) -> Path:
        self._written.append(name)
        return self._stage / name

    def planned(self, pattern: Pattern) -> None:
        """Queue the figures of the plan itself: time series, plan view and joints.

        Each figure is queued once, as soon as the pattern can draw it: called with the
        plan alone, then again with its joint motion, it queues the joints' figure then.
        """
        from ezr.report import plots

        if not self._figures:
            return
        if "pattern_time.png" not in self._written:
            path = self._put("pattern_time.png")
            self._worker.submit(plots.plot_pattern_timeseries, pattern, path)
            self._worker.submit(plots.plot_pattern_xy, pattern, self._put("pattern_xy.png"))
        if pattern.q is not None and "joints.png" not in self._written:
            self._worker.submit(plots.plot_joints, pattern, self._put("joints.png"))
            # The table is the plan's with its joints (the check adds no column to it).
            self._worker.submit(Pattern.save_csv, pattern, self._put("pattern.csv"), draws=False)

    def checked(self, pattern: Pattern, metrics: dict[str, Any] | None = None) -> None:
        """Write the checked pattern's data, multibody figure, snapshots and metrics.

        The snapshots are rendered here (MuJoCo), the figures and data files written by
        the worker. The table (``pattern.csv``) is the plan's (:meth:`planned`, with its
        joints); queued here if it was not.
        """
        from ezr.report import plots
        from ezr.report.render import save_snapshot_strip

        if "multibody_zmp" in pattern.extra and self._figures:
            path = self._put("multibody_zmp.png")
            self._worker.submit(plots.plot_multibody_zmp, pattern, path)
        if pattern.q is not None and self._figures:
            images, times = _snapshot_frames(pattern)  # rendered here, MuJoCo
            title = f"Planned walk (kinematic replay), IAMR mode '{pattern.meta['iamr_mode']}'"
            self._worker.submit(save_snapshot_strip, images, times, self._put("snapshots.png"),
                                title)  # fmt: skip
        self._worker.submit(Pattern.save, pattern, self._put("pattern.npz"), draws=False)
        if "pattern.csv" not in self._written:
            self._worker.submit(Pattern.save_csv, pattern, self._put("pattern.csv"), draws=False)
        if metrics is not None:
            self.write_metrics(metrics)

    def write_metrics(self, metrics: dict[str, Any]) -> None:
        """Write ``metrics.json``."""
        write_json(self._put("metrics.json"), metrics)


def write_pattern_outputs(
    pattern: Pattern,
    out_dir: str | Path,
    metrics: dict[str, Any] | None = None,
    worker: FigureWorker | None = None,
) -> list[Path]:
    """Write ``pattern.npz``, ``pattern.csv``, the figures and ``metrics.json``.

    The joint figures and the snapshot strip are written when the pattern has joint
    angles; the multibody figure when it carries the multibody arrays
    (:class:`PatternFiles`, the figures in a worker beside this process). With
    ``worker``, the files go straight into ``out_dir`` (a folder the caller stages) and
    the figures are left queued in it: the caller waits for them.

    Returns:
        The paths written, in ``out_dir``.
    """
    own = worker is None
    beside = FigureWorker() if worker is None else contextlib.nullcontext(worker)
    with beside as started, PatternFiles(out_dir, started, staged=own) as files:
        files.planned(pattern)
        files.checked(pattern, metrics)
    return files.paths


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
