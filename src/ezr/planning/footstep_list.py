"""A footstep plan: the soles a walk stands on, steps to and stops on, in order.

A plan is a list of footsteps, each a sole center's pose on the floor (world frame, x
forward at the start, y to the left, yaw counter-clockwise from x seen from above):

* footsteps 1 and 2 are the soles the robot stands on before it walks, the left then
  the right;
* every later footstep is a landing: that foot swings to it while the other foot
  supports, so the landings alternate feet; there are at least 2;
* the last two footsteps are the soles it stops on.

A landing's ``single_support_s`` is the single support during which its foot swings
there, its ``double_support_s`` the double support after it lands (after the last one:
the stop); ``None`` takes the gait's. Yaws are continuous, not wrapped: 350° after 10°
is a turn of 340°, not of −20°.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from ezr.errors import ConfigError
from ezr.limits import MAX_DOUBLE_SUPPORT_S, MAX_FOOTSTEPS
from ezr.params import GaitParams

__all__ = ["FEET", "Foot", "Footstep", "FootstepPlan", "other_foot"]

Foot = Literal["left", "right"]
FEET: tuple[Foot, Foot] = ("left", "right")
#: Largest |x|, |y| of a footstep [m] and |yaw| [deg]: far beyond any walk, small enough
#: that no arithmetic on them overflows or loses the millimetre.
MAX_POSITION_M = 1e4
MAX_YAW_DEG = 1e6


def other_foot(foot: str) -> Foot:
    """The other foot: ``"right"`` for ``"left"`` and the reverse."""
    return "right" if foot == "left" else "left"


def _number(name: str, value: object, bound: float) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float | np.floating | np.integer):
        raise ConfigError(f"{name}={value!r} must be a number")
    number = float(value)
    if not math.isfinite(number):
        raise ConfigError(f"{name}={value!r} must be a finite number")
    if abs(number) > bound:
        raise ConfigError(f"{name}={value!r} is out of range: valid is [{-bound:g}, {bound:g}]")
    return number


@dataclass(frozen=True)
class Footstep:
    """One sole center's pose on the floor, and the timing of the step to it.

    Attributes:
        foot: ``"left"`` or ``"right"``.
        x_m: sole center's x, world frame [m].
        y_m: sole center's y, world frame [m].
        yaw_deg: sole's heading, counter-clockwise from the world's x axis [deg].
        single_support_s: duration of the single support during which the foot swings
            to this footstep [s]; None: the gait's ``single_support_s``.
        double_support_s: duration of the double support after it lands [s] (after the
            last footstep: the stop, instead of the gait's ``stop_s``); None: the gait's.
    """

    foot: Foot
    x_m: float
    y_m: float
    yaw_deg: float = 0.0
    single_support_s: float | None = None
    double_support_s: float | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.foot, str) or self.foot not in FEET:
            raise ConfigError(f"foot={self.foot!r} is not valid: use left or right")
        object.__setattr__(self, "x_m", _number("x_m", self.x_m, MAX_POSITION_M))
        object.__setattr__(self, "y_m", _number("y_m", self.y_m, MAX_POSITION_M))
        object.__setattr__(self, "yaw_deg", _number("yaw_deg", self.yaw_deg, MAX_YAW_DEG))
        for name in ("single_support_s", "double_support_s"):
            value = getattr(self, name)
            if value is None:
                continue
            number = _number(name, value, MAX_DOUBLE_SUPPORT_S)
            if number <= 0.0:
                raise ConfigError(
                    f"{name}={value!r} must be > 0 (or left out for the gait's); valid is "
                    f"(0, {MAX_DOUBLE_SUPPORT_S:g}]"
                )
            object.__setattr__(self, name, number)

    @property
    def yaw_rad(self) -> float:
        """The sole's heading [rad]."""
        return math.radians(self.yaw_deg)

    @property
    def pose(self) -> NDArray[np.float64]:
        """(3,) the sole center's x [m], y [m] and heading [rad], world frame."""
        return np.array([self.x_m, self.y_m, self.yaw_rad])

    @property
    def timed(self) -> bool:
        """Whether it sets a duration of its own."""
        return self.single_support_s is not None or self.double_support_s is not None


@dataclass(frozen=True)
class FootstepPlan:
    """A walk's footsteps: standing, the landings in order, standing (module docstring).

    Attributes:
        rows: the footsteps; ``rows[0]`` the standing left sole, ``rows[1]`` the
            standing right one, ``rows[2:]`` the landings, alternating feet, at least 2
            and at most :data:`~ezr.limits.MAX_FOOTSTEPS`.
    """

    rows: tuple[Footstep, ...]

    def __post_init__(self) -> None:
        rows = tuple(self.rows)
        object.__setattr__(self, "rows", rows)
        for i, row in enumerate(rows):
            if not isinstance(row, Footstep):
                raise ConfigError(f"footstep {i + 1}={row!r:.60} is not a Footstep")
        if len(rows) < 4:
            raise ConfigError(
                f"a footstep plan of {len(rows)} footsteps is too short: it needs the two "
                "standing soles (left, right) and at least 2 landings"
            )
        if len(rows) - 2 > MAX_FOOTSTEPS:
            raise ConfigError(
                f"a footstep plan of {len(rows) - 2} steps is too long: at most "
                f"{MAX_FOOTSTEPS} landings (and the 2 standing soles) are allowed"
            )
        for i, foot in enumerate(("left", "right")):
            if rows[i].foot != foot:
                raise ConfigError(
                    f"footstep {i + 1} ({rows[i].foot}) must be the {foot} foot: a plan "
                    "starts with the soles it stands on, the left then the right"
                )
            if rows[i].timed:
                raise ConfigError(
                    f"footstep {i + 1} ({foot}) is a standing sole and takes no "
                    "single_support_s or double_support_s: leave them empty (the start "
                    "is the gait's start_s)"
                )
        for i in range(3, len(rows)):
            if rows[i].foot == rows[i - 1].foot:
                raise ConfigError(
                    f"footstep {i + 1} ({rows[i].foot}) follows a {rows[i - 1].foot} "
                    f"landing (footstep {i}): the landings must alternate feet (each is a "
                    "swing of its foot while the other supports)"
                )

    @property
    def start(self) -> tuple[Footstep, Footstep]:
        """The two soles the robot stands on before it walks: (left, right)."""
        return self.rows[0], self.rows[1]

    @property
    def landings(self) -> tuple[Footstep, ...]:
        """The landings in order, one per single support."""
        return self.rows[2:]

    @property
    def final(self) -> tuple[Footstep, Footstep]:
        """The two soles the robot stops on (the last two landings), in plan order."""
        return self.rows[-2], self.rows[-1]

    @property
    def steps(self) -> int:
        """Number of steps (single supports, landings)."""
        return len(self.rows) - 2

    @property
    def first_support(self) -> Foot:
        """The foot that supports the first step (the other one swings first)."""
        return other_foot(self.rows[2].foot)

    def swings(self) -> list[tuple[int, int, int]]:
        """Per landing, the row indices (support, lift-off, landing), 0-based.

        The support sole is the other foot's last footstep, the lift-off the swing
        foot's own last footstep (a standing sole for the first landing of each foot).
        """
        last = {"left": 0, "right": 1}
        out = []
        for i in range(2, len(self.rows)):
            foot = self.rows[i].foot
            out.append((last[other_foot(foot)], last[foot], i))
            last[foot] = i
        return out

    def durations(self, gait: GaitParams) -> list[tuple[float, float]]:
        """Per landing: its single support and the double support after it [s].

        A footstep's own durations where it sets them, the gait's elsewhere; the last
        double support is the stop (``gait.stop_s`` unless the last footstep sets it).
        """
        out = []
        for i, row in enumerate(self.landings):
            last = i == self.steps - 1
            single = gait.single_support_s if row.single_support_s is None else row.single_support_s
            double = gait.stop_s if last else gait.double_support_s
            out.append((single, double if row.double_support_s is None else row.double_support_s))
        return out

    def total_samples(self, gait: GaitParams, dt: float) -> int:
        """Samples of the walk at control period ``dt`` [s], both ends included."""
        phases = [gait.start_s, *(d for pair in self.durations(gait) for d in pair)]
        return sum(round(d / dt) for d in phases) + 1
