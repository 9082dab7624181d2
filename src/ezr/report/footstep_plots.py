"""Top view of a walk: planned and landed footsteps, CoM and ZMP paths, heading.

:func:`plot_footsteps` draws, from a :class:`~ezr.sim.simulate.SimulationResult`, every
touch-down's planned sole outline (dashed) and landed one (solid), the planned and
measured CoM paths, the measured ZMP in single support, the headings as short arrows, and
below it the pelvis heading against time, planned and measured.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ezr.pattern import SUPPORT_DOUBLE
from ezr.planning.frames import quat_yaw
from ezr.report.plots import new_figure, save_figure, sole_outline

if TYPE_CHECKING:
    from matplotlib.axes import Axes

    from ezr.sim.simulate import SimulationResult

__all__ = ["plot_footsteps"]

_COLORS = {1: "tab:blue", 2: "tab:red"}


def _pelvis_heading(qpos: NDArray[Any]) -> NDArray[Any]:
    return np.unwrap(quat_yaw(*qpos[:, 3:7].T))


def _draw_soles(ax: Axes, result: SimulationResult, length: float, width: float) -> None:
    for row in result.landings:
        color = _COLORS[int(row[1])]
        for (x, y, yaw), style in (((row[2], row[3], row[4]), "--"),
                                   ((row[7], row[8], row[9]), "-")):  # fmt: skip
            outline = sole_outline(x, y, yaw, length, width)
            ax.plot(outline[:, 0], outline[:, 1], color=color, lw=0.9, ls=style)
            tip = 0.4 * length
            ax.plot([x, x + tip * np.cos(yaw)], [y, y + tip * np.sin(yaw)], color=color,
                    lw=0.9, ls=style)  # fmt: skip


def plot_footsteps(result: SimulationResult, path: str | Path) -> Path:
    """Planned (dashed) and landed (solid) soles, CoM and ZMP paths; heading in time."""
    robot = (result.meta.get("parameters") or {}).get("robot", {})
    length = float(robot.get("foot_length_m", 0.22))
    width = float(robot.get("foot_width_m", 0.12))
    fig, (top, heading) = new_figure(2, 1, figsize=(8, 9), gridspec_kw={"height_ratios": [3, 1]})
    _draw_soles(top, result, length, width)
    top.plot(result.com_ref[:, 0], result.com_ref[:, 1], color="0.4", lw=1.2, ls="--",
             label="CoM planned")  # fmt: skip
    top.plot(result.com[:, 0], result.com[:, 1], color="k", lw=1.2, label="CoM measured")
    single = result.support != SUPPORT_DOUBLE
    zmp = np.where(single[:, None], result.zmp, np.nan)
    top.plot(zmp[:, 0], zmp[:, 1], color="tab:green", lw=0.6, label="ZMP measured (single support)")
    top.plot([], [], color="0.3", ls="--", lw=0.9, label="soles planned")
    top.plot([], [], color="0.3", ls="-", lw=0.9, label="soles landed")
    top.set_aspect("equal", adjustable="datalim")
    top.set_xlabel("x [m]")
    top.set_ylabel("y [m]")
    top.grid(alpha=0.3)
    top.legend(loc="best", fontsize=8)
    top.set_title("Footsteps seen from above (left blue, right red)")
    heading.plot(result.t, np.degrees(result.heading_ref), color="0.4", ls="--", label="planned")
    heading.plot(result.t, np.degrees(_pelvis_heading(result.qpos)), color="k", label="measured")
    if result.fell and result.fall_time is not None:
        heading.axvline(result.fall_time, color="k", ls=":", lw=1.0, label="fall")
    heading.set_xlabel("t [s]")
    heading.set_ylabel("pelvis heading [deg]")
    heading.grid(alpha=0.3)
    heading.legend(loc="best", fontsize=8)
    fig.tight_layout()
    return save_figure(fig, path)
