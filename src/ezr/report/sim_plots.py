"""Figures of a closed-loop simulation, after the paper's Figs. 5-10 (matplotlib, Agg).

Every function takes a :class:`~ezr.sim.simulate.SimulationResult` (or several) and a path,
writes a PNG atomically and returns the path. Angles are shown in degrees, lengths in
metres, forces in newtons; single-support phases are shaded (left blue, right red) and a
fall is marked by a vertical line.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ezr.pattern import SUPPORT_LEFT, SUPPORT_RIGHT
from ezr.report.plots import new_figure, save_figure, shade_phases

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from ezr.pattern import Pattern
    from ezr.report.side_by_side import FigureWorker
    from ezr.sim.simulate import SimulationResult

__all__ = [
    "FIGURE_NAMES",
    "plot_com",
    "plot_grf",
    "plot_iamr_compare",
    "plot_simulation",
    "plot_step_traces",
    "plot_torso",
    "plot_torso_compare",
    "plot_zmp",
]

#: The figures :func:`plot_simulation` writes.
FIGURE_NAMES: tuple[str, ...] = ("grf.png", "torso.png", "com.png", "zmp.png", "footsteps.png")

_LEFT = "tab:blue"
_RIGHT = "tab:red"


def _figure(*args: Any, **kwargs: Any) -> tuple[Figure, Any]:
    return new_figure(*args, **kwargs)


def _label(result: SimulationResult) -> str:
    """``IAMR mode 'euler'`` plus the stabilizer, if any."""
    text = f"IAMR mode '{result.iamr_mode}'"
    stabilizer = result.meta.get("stabilizer")
    text += f", stabilizer '{stabilizer}'" if stabilizer else ", no stabilizer"
    if result.fell:
        text += f", FELL at t={result.fall_time:.2f} s"
    return text


def _decorate(
    ax: Axes, result: SimulationResult, *, shade: bool = True, label: bool = True
) -> None:
    if shade:
        shade_phases(ax, result.t, result.support, label=label)
    if result.fell and result.fall_time is not None:
        ax.axvline(result.fall_time, color="k", lw=1.2, ls="-.",
                   label="fall detected" if label else None)  # fmt: skip
    ax.grid(alpha=0.3)


def _only(values: NDArray[np.float64], mask: NDArray[np.bool_]) -> NDArray[np.float64]:
    """``values`` with NaN where ``mask`` is false (breaks the plotted line)."""
    out = np.array(values, dtype=float)
    out[~mask] = np.nan
    return out


def plot_grf(result: SimulationResult, path: str | Path) -> Path:
    """Fig. 5: normal ground reaction force of each foot against time, with m·g."""
    fig, ax = _figure(figsize=(10, 3.8))
    _decorate(ax, result)
    ax.plot(result.t, result.grf_right, color=_RIGHT, lw=1.2, label="right foot")
    ax.plot(result.t, result.grf_left, color=_LEFT, lw=1.2, label="left foot")
    mg = float(result.meta.get("mass", np.nan)) * float(result.meta.get("gravity", 9.81))
    if np.isfinite(mg):
        ax.axhline(mg, color="k", lw=0.9, ls="--", label=f"m·g = {mg:.0f} N")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("normal force [N]")
    ax.set_ylim(bottom=min(0.0, float(np.nanmin(result.grf_left)) - 5.0))
    ax.set_title(f"Ground reaction force (simulation), {_label(result)}")
    ax.legend(loc="upper right", fontsize=8, ncols=3)
    return save_figure(fig, path)


def plot_torso(result: SimulationResult, path: str | Path) -> Path:
    """Fig. 6: torso roll and pitch angles against time [deg]."""
    fig, ax = _figure(figsize=(10, 3.8))
    _decorate(ax, result)
    ax.plot(result.t, np.degrees(result.torso_roll), color="tab:red", lw=1.2, label="roll")
    ax.plot(result.t, np.degrees(result.torso_pitch), color="tab:blue", lw=1.2, label="pitch")
    ax.axhline(0.0, color="k", lw=0.6)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("torso angle [deg]")
    ax.set_title(f"Torso angles (simulation), {_label(result)}")
    ax.legend(loc="upper left", fontsize=8, ncols=4)
    return save_figure(fig, path)


def plot_torso_compare(results: Mapping[str, SimulationResult], path: str | Path) -> Path:
    """Fig. 6 overlay: torso roll and pitch of several IAMR modes on one axis.

    The paper's mode (``euler``) is drawn solid (roll red, pitch blue); the others
    dotted (``zero``: roll green, pitch magenta, as in the paper).
    """
    fig, ax = _figure(figsize=(10, 4.2))
    extra = [("tab:green", "tab:pink"), ("tab:orange", "tab:cyan"), ("tab:olive", "tab:purple")]
    first = next(iter(results.values()))
    shade_phases(ax, first.t, first.support)
    others = 0
    for mode, result in results.items():
        if mode == "euler":
            colors, ls = ("tab:red", "tab:blue"), "-"
        elif mode == "zero":
            colors, ls = ("tab:green", "m"), ":"
        else:
            colors, ls = extra[others % len(extra)], "--"
            others += 1
        tag = f"{mode}" + (f" (fell {result.fall_time:.2f} s)" if result.fell else "")
        ax.plot(result.t, np.degrees(result.torso_roll), color=colors[0], ls=ls, lw=1.3,
                label=f"roll, {tag}")  # fmt: skip
        ax.plot(result.t, np.degrees(result.torso_pitch), color=colors[1], ls=ls, lw=1.3,
                label=f"pitch, {tag}")  # fmt: skip
        if result.fell and result.fall_time is not None:
            ax.axvline(result.fall_time, color=colors[0], lw=0.8, ls="-.")
    ax.axhline(0.0, color="k", lw=0.6)
    ax.grid(alpha=0.3)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("torso angle [deg]")
    runs: dict[str, list[str]] = {}
    for label, r in results.items():
        runs.setdefault(r.meta.get("stabilizer") or "none", []).append(label)
    stab = (
        "open loop"
        if list(runs) == ["none"]
        else "; ".join(
            ("open loop" if s == "none" else f"stabilizer {s}") + ": " + ", ".join(labels)
            for s, labels in runs.items()
        )
    )
    ax.set_title(f"Torso angles by IAMR mode (simulation, {stab})")
    ax.legend(loc="upper left", fontsize=8, ncols=3)
    return save_figure(fig, path)


def _mode_color(i: int) -> str:
    return ("tab:red", "tab:green", "tab:blue", "tab:orange", "tab:purple")[i % 5]


def plot_iamr_compare(patterns: Mapping[str, Pattern], path: str | Path, steps: int = 3) -> Path:
    """Each planner's IAMR against the robot's true centroidal L̇ along its own plan.

    Two panels (L̇x, L̇y) over ``steps`` steps from the second single support: per mode,
    the IAMR its ZMP equations used (``pattern.iamr``, dashed) and the whole robot's
    centroidal angular momentum rate along the planned joint motion (MuJoCo inverse
    dynamics, ``pattern.extra["multibody_angmom_rate"]``, solid); the legend gives their
    correlation over single support.
    """
    fig, axes = _figure(2, 1, figsize=(10, 6), sharex=True)
    first = next(iter(patterns.values()))
    singles = [ph for ph in first.phases if ph["kind"] == "single"]
    t0 = singles[min(1, len(singles) - 1)]["t_start"]
    t1 = singles[min(steps, len(singles) - 1)]["t_end"]
    window = (first.t >= t0) & (first.t <= t1)
    for ax in axes:
        shade_phases(ax, first.t[window], first.support[window])
    for i, (mode, pattern) in enumerate(patterns.items()):
        robot = pattern.extra.get("multibody_angmom_rate")
        if robot is None:
            continue
        single = pattern.support != 0
        for axis, ax in enumerate(axes):
            a, b = pattern.iamr[single, axis], robot[single, axis]
            corr = np.corrcoef(a, b)[0, 1] if np.std(a) > 1e-12 else float("nan")
            color = _mode_color(i)
            ax.plot(pattern.t[window], robot[window, axis], color=color, lw=1.0,
                    label=f"robot L̇ along the '{mode}' plan")  # fmt: skip
            ax.plot(pattern.t[window], pattern.iamr[window, axis], color=color, lw=1.6,
                    ls="--", label=f"'{mode}' planner IAMR (corr {corr:+.2f})")  # fmt: skip
    for axis, ax in enumerate(axes):
        ax.set_ylabel(f"L̇{'xy'[axis]} about the CoM [N·m]")
        ax.grid(alpha=0.3)
        ax.legend(loc="center left", bbox_to_anchor=(1.01, 0.5), fontsize=8)
    axes[-1].set_xlabel("t [s]")
    axes[0].set_title("Planner IAMR against the whole robot's centroidal L̇ (planned motion)")
    fig.tight_layout()
    return save_figure(fig, path)


def plot_step_traces(results: Mapping[str, SimulationResult], path: str | Path) -> Path:
    """Per-step traces: torso roll and the measured lateral CoP over every steady step.

    Each steady single support (the 2nd to the second-to-last; all of them in walks of
    fewer than three steps) is drawn from its start,
    one thin line per step and the mean thick, with the sign mirrored for left-foot steps
    so that + is towards the outer edge of the support sole. The torso roll follows the
    lateral CoP across the sole: the support foot rocks on its (soft) contact.
    """
    fig, axes = _figure(2, 1, figsize=(10, 6), sharex=True)
    for i, (mode, result) in enumerate(results.items()):
        color = _mode_color(i)
        singles = [(a, b, s) for a, b, s in result.single_support_intervals()]
        traces_roll, traces_cop = [], []
        steady = singles[1:-1] if len(singles) >= 3 else singles
        for a, b, support in steady:
            if result.fell and result.fall_time is not None and b > result.fall_time:
                break
            sel = (result.t >= a) & (result.t < b)
            outward = 1.0 if support == SUPPORT_LEFT else -1.0
            traces_roll.append(np.degrees(result.torso_roll[sel]) * outward)
            traces_cop.append(result.zmp_support[sel, 1] * outward * 1e3)
        if not traces_roll:
            continue
        length = min(len(r) for r in traces_roll)
        tau = result.t[:length] - result.t[0]
        for roll, cop in zip(traces_roll, traces_cop, strict=True):
            axes[0].plot(tau, roll[:length], color=color, lw=0.4, alpha=0.4)
            axes[1].plot(tau, cop[:length], color=color, lw=0.4, alpha=0.4)
        mean_roll = np.mean([r[:length] for r in traces_roll], axis=0)
        mean_cop = np.nanmean([c[:length] for c in traces_cop], axis=0)
        axes[0].plot(tau, mean_roll, color=color, lw=2.0,
                     label=f"{mode}: p-p {np.ptp(mean_roll):.2f}°")  # fmt: skip
        travel = np.nanmax(mean_cop) - np.nanmin(mean_cop)
        axes[1].plot(tau, mean_cop, color=color, lw=2.0, label=f"{mode}: p-p {travel:.0f} mm")
    axes[0].set_ylabel("torso roll, + outward [deg]")
    axes[1].set_ylabel("lateral CoP in the sole,\n+ outward [mm]")
    axes[1].set_xlabel("time since the start of the single support [s]")
    axes[0].set_title("Steady steps overlaid (thin: each step, thick: mean)")
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.legend(loc="center left", bbox_to_anchor=(1.01, 0.5), fontsize=8)
    fig.tight_layout()
    return save_figure(fig, path)


def plot_com(result: SimulationResult, path: str | Path) -> Path:
    """Figs. 7-8: CoM x and y, reference and response, in the support-foot frame."""
    fig, axes = _figure(2, 1, figsize=(12, 6.4), sharex=True)
    t = result.t
    for row, (ax, axis) in enumerate(zip(axes, "xy", strict=True)):
        _decorate(ax, result, label=row == 0)
        i = "xy".index(axis)
        for foot, name, ref_color, resp_color in (
            (SUPPORT_RIGHT, "right", "tab:red", "tab:green"),
            (SUPPORT_LEFT, "left", "tab:blue", "m"),
        ):
            mask = result.frame_foot == foot
            ax.plot(t, _only(result.com_ref_support[:, i], mask), color=ref_color, lw=1.4,
                    label=f"reference, {name} foot frame")  # fmt: skip
            ax.plot(t, _only(result.com_support[:, i], mask), color=resp_color, lw=1.4, ls=":",
                    label=f"response, {name} foot frame")  # fmt: skip
        ax.set_ylabel(f"CoM {axis} [m]")
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, borderaxespad=0.0)
    axes[-1].set_xlabel("t [s]")
    axes[0].set_title(f"CoM in the support-foot frame (simulation), {_label(result)}")
    return save_figure(fig, path)


def plot_zmp(result: SimulationResult, path: str | Path) -> Path:
    """Figs. 9-10: measured ZMP x and y in the support-foot frame, with the polygon bounds."""
    fig, axes = _figure(2, 1, figsize=(12, 6.4), sharex=True)
    t = result.t
    bounds = result.polygon_support_bounds
    for row, (ax, axis) in enumerate(zip(axes, "xy", strict=True)):
        _decorate(ax, result, label=row == 0)
        i = "xy".index(axis)
        lo, hi = bounds[:, 2 * i], bounds[:, 2 * i + 1]
        ax.plot(t, lo, color="k", lw=1.0, label="support polygon bounds" if row == 0 else None)
        ax.plot(t, hi, color="k", lw=1.0)
        ax.plot(t, result.zmp_ref_support[:, i], color="tab:green", lw=1.0, ls="--",
                label="ZMP reference")  # fmt: skip
        ax.plot(t, result.zmp_support[:, i], color="tab:orange", lw=1.2, label="ZMP measured")
        finite = np.isfinite(result.zmp_support[:, i])
        if finite.any():
            span = np.nanmax(np.abs(np.r_[lo, hi, result.zmp_support[finite, i]]))
            ax.set_ylim(-1.1 * span, 1.1 * span)
        ax.set_ylabel(f"ZMP {axis} [m]")
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, borderaxespad=0.0)
    axes[-1].set_xlabel("t [s]")
    axes[0].set_title(f"ZMP in the support-foot frame (simulation), {_label(result)}")
    return save_figure(fig, path)


def plot_stabilizer(result: SimulationResult, path: str | Path) -> Path:
    """The stabilizer's signals over the walk.

    DCM reference (the plan as the footstep adjustments shifted it) and estimate,
    planned, corrected and measured ZMP (x and y, world), ankle torques, the CoM
    correction and, when a foot was moved, the footstep adjustments.
    """
    c = result.control
    fig, axes = _figure(4, 1, figsize=(12, 11), sharex=True)
    t = result.t
    ax = axes[0]
    _decorate(ax, result)
    for i, (axis, color) in enumerate((("x", "tab:blue"), ("y", "tab:red"))):
        ax.plot(t, c["dcm_ref"][:, i], color=color, lw=1.4, label=f"DCM {axis} reference")
        ax.plot(t, c["dcm"][:, i], color=color, lw=1.0, ls=":", label=f"DCM {axis} estimated")
    ax.set_ylabel("DCM [m]")
    ax = axes[1]
    _decorate(ax, result, label=False)
    for i, (axis, color) in enumerate((("x", "tab:blue"), ("y", "tab:red"))):
        ax.plot(t, result.zmp_ref[:, i], color="k", lw=0.8, ls="--",
                label="ZMP planned" if i == 0 else None)  # fmt: skip
        ax.plot(t, c["zmp_desired"][:, i], color=color, lw=1.4, label=f"ZMP {axis} corrected")
        ax.plot(t, result.zmp[:, i], color=color, lw=0.7, alpha=0.6,
                label=f"ZMP {axis} measured (simulator)")  # fmt: skip
    ax.set_ylabel("ZMP [m]")
    ax = axes[2]
    _decorate(ax, result, label=False)
    for f, (foot, color) in enumerate((("left", "tab:blue"), ("right", "tab:red"))):
        ax.plot(t, c["ankle_torque"][:, f, 0], color=color, lw=1.0,
                label=f"{foot} ankle, about x (roll)")  # fmt: skip
        ax.plot(t, c["ankle_torque"][:, f, 1], color=color, lw=1.0, ls="--",
                label=f"{foot} ankle, about y (pitch)")  # fmt: skip
    ax.set_ylabel("floor torque about\nsole center (F/T) [N·m]")
    ax = axes[3]
    _decorate(ax, result, label=False)
    ax.plot(t, 1000 * c["com_correction"][:, 0], color="tab:blue", label="CoM correction x")
    ax.plot(t, 1000 * c["com_correction"][:, 1], color="tab:red", label="CoM correction y")
    offset = c.get("foot_offset")
    if offset is not None and np.nanmax(np.abs(offset), initial=0.0) > 0.0:
        for f, (foot, style) in enumerate((("left", ":"), ("right", "-."))):
            for i, (axis, color) in enumerate((("x", "tab:blue"), ("y", "tab:red"))):
                ax.plot(t, 1000 * offset[:, f, i], color=color, lw=1.0, ls=style,
                        label=f"{foot} foot step adjustment {axis}")  # fmt: skip
        ax.set_ylabel("CoM correction,\nstep adjustment [mm]")
    else:
        ax.set_ylabel("CoM correction [mm]")
    axes[-1].set_xlabel("t [s]")
    for ax in axes:
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, borderaxespad=0.0)
    gains = result.meta.get("stabilizer_gains") or {}
    axes[0].set_title(
        f"DCM stabilizer, {_label(result)}, profile '{result.meta.get('profile', 'ideal')}'\n"
        f"k = {gains.get('dcm_gain_per_s', float('nan')):g} /s, "
        f"D = {gains.get('ankle_damping_nms_per_rad', float('nan')):g} N·m·s/rad, "
        f"feed-forward {'on' if gains.get('feedforward') else 'off'}",
        fontsize=10,
    )
    return save_figure(fig, path)


def _simulation_jobs(result: SimulationResult, out: Path) -> list[tuple[Any, tuple[Any, ...]]]:
    from ezr.report.footstep_plots import plot_footsteps

    jobs: list[tuple[Any, tuple[Any, ...]]] = [
        (plot_grf, (result, out / "grf.png")),
        (plot_torso, (result, out / "torso.png")),
        (plot_com, (result, out / "com.png")),
        (plot_zmp, (result, out / "zmp.png")),
        (plot_footsteps, (result, out / "footsteps.png")),
    ]
    if result.control:
        jobs.append((plot_stabilizer, (result, out / "stabilizer.png")))
    return jobs


def _write_all(result: SimulationResult, out: Path) -> list[Path]:
    return [fn(*args) for fn, args in _simulation_jobs(result, out)]


def plot_simulation(
    result: SimulationResult, out_dir: str | Path, worker: FigureWorker | None = None
) -> list[Path]:
    """Write every single-run figure into ``out_dir``.

    :data:`FIGURE_NAMES`, and ``stabilizer.png`` when a stabilizer ran. Half of them in a
    forked worker beside this process; with ``worker`` (one the caller waits for), all of
    them there, queued: this call returns before they are written.
    """
    from ezr.report.side_by_side import write_side_by_side

    out = Path(out_dir)
    jobs = _simulation_jobs(result, out)
    if worker is not None:
        worker.submit(_write_all, result, out)  # one job: the result crosses once
        return [args[1] for _, args in jobs]
    return write_side_by_side(jobs[:3], jobs[3:])
