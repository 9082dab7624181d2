"""Velocity command schedules: what :class:`ezr.control.replan.Replanner` walks.

A schedule (:class:`Commands`) is segments of forward, leftward and turning speed in the
walk's heading frame, each for a duration, then a stop; :func:`read_commands` reads one
from a TOML file (``ezr simulate --commands``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from ezr.config_file import read_toml
from ezr.errors import ConfigError

__all__ = ["MAX_HORIZON_STEPS", "Commands", "Segment", "read_commands"]

#: One command segment: vx [m/s], vy [m/s], wz [rad/s], duration [s].
Segment = tuple[float, float, float, float]
#: The most steps a replan looks ahead.
MAX_HORIZON_STEPS = 20


@dataclass(frozen=True)
class Commands:
    """A velocity command schedule and the replanning horizon.

    Attributes:
        segments: ``(vx_mps, vy_mps, wz_radps, duration_s)`` in order: forward and
            leftward speed in the walk's heading frame [m/s], turning rate [rad/s], and
            how long [s]; the walk stops after the last.
        horizon_steps: steps each replan plans ahead (a closing step and the stop follow).
    """

    segments: tuple[Segment, ...]
    horizon_steps: int = 3

    def __post_init__(self) -> None:
        h = self.horizon_steps
        if isinstance(h, bool) or not isinstance(h, int) or not 1 <= h <= MAX_HORIZON_STEPS:
            raise ConfigError(
                f"horizon_steps={h!r} is not valid: use an integer in [1, {MAX_HORIZON_STEPS}]"
            )

    def path(self) -> tuple[float, float]:
        """The command's path length [m] and total turn [rad], integrated exactly."""
        length = sum(math.hypot(vx, vy) * duration for vx, vy, _, duration in self.segments)
        turn = sum(wz * duration for _, _, wz, duration in self.segments)
        return float(length), float(turn)

    @property
    def duration_s(self) -> float:
        """The schedule's length [s]."""
        return float(sum(s[3] for s in self.segments))

    def after(self, t0: float, span: float = math.inf) -> tuple[Segment, ...]:
        """The segments of the window ``[t0, t0 + span)`` of the schedule [s]."""
        out, start = [], 0.0
        for vx, vy, wz, duration in self.segments:
            lo, hi = max(t0, start), min(t0 + span, start + duration)
            if hi - lo > 1e-9:
                out.append((vx, vy, wz, hi - lo))
            start += duration
        return tuple(out)


def read_commands(path: str | Path) -> Commands:
    """A command schedule from TOML: ``horizon_steps`` and ``[[segment]]`` tables.

    Each ``[[segment]]`` has ``vx_mps``, ``vy_mps``, ``wz_radps`` (each 0 when omitted)
    and ``duration_s``.

    Raises:
        ConfigError: the file is not valid TOML, a key is unknown or a value invalid.
    """
    data = read_toml(path, "commands file")
    unknown = sorted(set(data) - {"segment", "horizon_steps"})
    if unknown:
        raise ConfigError(f"commands file: unknown key {unknown[0]!r}: valid are horizon_steps, "
                          "[[segment]]")  # fmt: skip
    tables = data.get("segment")
    if not isinstance(tables, list) or not tables:
        raise ConfigError("commands file: give at least one [[segment]] table")
    keys = ("vx_mps", "vy_mps", "wz_radps", "duration_s")
    segments = []
    for i, table in enumerate(tables):
        if not isinstance(table, dict):
            raise ConfigError(f"commands file: segment {i + 1} must be a table")
        bad = sorted(set(table) - set(keys))
        if bad:
            raise ConfigError(f"commands file: segment {i + 1} has unknown key {bad[0]!r}: "
                              f"valid are {', '.join(keys)}")  # fmt: skip
        if "duration_s" not in table:
            raise ConfigError(f"commands file: segment {i + 1} needs duration_s")
        segments.append(tuple(table.get(k, 0.0) for k in keys))
    from ezr.planning.footstep_velocity import _checked

    return Commands(tuple(_checked(segments)), data.get("horizon_steps", 3))
