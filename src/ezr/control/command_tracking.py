"""How a velocity-command walk followed its command: path length and final heading."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

from ezr.planning.frames import quat_yaw, wrap_angle

if TYPE_CHECKING:
    from ezr.control.commands import Commands

__all__ = ["command_tracking"]


def command_tracking(commands: Commands, result: Any) -> dict[str, Any]:
    """How the walk followed the command: path length and heading against the command's.

    The travelled path is the polyline through the feet's midpoint after every
    touch-down (the stance the robot stood on, sway left out), from the start stance;
    the heading is the pelvis's at the end of the run.

    Args:
        commands: the schedule.
        result: the run's :class:`~ezr.sim.result.SimulationResult`.

    Returns:
        ``commanded_path_m``, ``travelled_path_m``, ``path_error_ratio`` (relative),
        ``commanded_turn_deg``, ``heading_final_deg``, ``heading_error_deg``.
    """
    length, turn = commands.path()
    feet = np.stack([result.sole_left[:, :2], result.sole_right[:, :2]])
    marks = [0.5 * (feet[0, 0] + feet[1, 0])]
    for row in result.landings:
        i = min(int(np.searchsorted(result.t, row[0])), result.t.shape[0] - 1)
        other = feet[1 if int(row[1]) == 1 else 0, i]
        marks.append(0.5 * (row[7:9] + other))
    marks.append(0.5 * (feet[0, -1] + feet[1, -1]))
    travelled = float(np.sum(np.linalg.norm(np.diff(np.array(marks), axis=0), axis=1)))
    heading = float(quat_yaw(*result.qpos[-1, 3:7]))
    error = float(wrap_angle(heading - turn))
    return {
        "commanded_path_m": length,
        "travelled_path_m": travelled,
        "path_error_ratio": (travelled - length) / length if length > 0 else None,
        "commanded_turn_deg": math.degrees(turn),
        "heading_final_deg": math.degrees(turn + error),
        "heading_error_deg": math.degrees(error),
    }
