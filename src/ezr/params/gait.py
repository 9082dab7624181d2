"""The walk: :class:`GaitParams` (``[gait]``)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar, Literal

from ezr.errors import ConfigError
from ezr.limits import MAX_DOUBLE_SUPPORT_S, _check_table

__all__ = ["GaitParams"]


@dataclass(frozen=True)
class GaitParams:
    """A straight walk from standing to standing.

    Attributes:
        steps: number of single-support phases (steps), at least 2.
        stride_m: step length, the forward distance between consecutive footsteps [m].
        step_width_m: lateral distance between the two feet's sole centers [m].
        single_support_s: duration of each single-support phase [s].
        double_support_s: duration of each double-support phase between steps [s].
        start_s: duration of the first double support, from standing to the first step [s].
        stop_s: duration of the last double support, from the last step to standing [s].
        zmp_x_m: ZMP reference ahead of the sole center in single support [m].
        zmp_y_m: ZMP reference offset from the sole center towards the other foot
            (inward) in single support [m]; negative values point outward.
        foot_height_m: peak height of the swing foot's sole above the floor [m].
        swing_rise_s: time the swing foot takes to rise to ``foot_height_m`` after
            lift-off (and to come down before touch-down) [s]; at most half of
            ``single_support_s``.
        first_support: which foot supports the first step, ``"right"`` or ``"left"``.
        double_support_order: 5 (position, velocity and acceleration at both ends) or 6
            (also the point-mass ZMP at mid-phase on the midpoint of the two adjacent ZMP
            references).
    """

    steps: int = 10
    stride_m: float = 0.08
    step_width_m: float = 0.16
    single_support_s: float = 0.4
    double_support_s: float = 0.2
    start_s: float = 1.0
    stop_s: float = 1.0
    zmp_x_m: float = 0.045
    zmp_y_m: float = 0.02
    foot_height_m: float = 0.04
    swing_rise_s: float = 0.1
    first_support: Literal["right", "left"] = "right"
    double_support_order: int = 5

    #: Valid range ``[low, high]`` of each field, checked in field order.
    _RANGES: ClassVar[dict[str, tuple[float, float]]] = {
        "steps": (2, 1000),
        "stride_m": (0.0, 2.0),
        "step_width_m": (0.0, 2.0),
        "single_support_s": (0.0, MAX_DOUBLE_SUPPORT_S),
        "double_support_s": (0.0, MAX_DOUBLE_SUPPORT_S),
        "start_s": (0.0, MAX_DOUBLE_SUPPORT_S),
        "stop_s": (0.0, MAX_DOUBLE_SUPPORT_S),
        "zmp_x_m": (-1.0, 1.0),
        "zmp_y_m": (-1.0, 1.0),
        "foot_height_m": (0.0, 0.5),
    }
    #: Fields that must be > 0 (checked before their range).
    _POSITIVE: ClassVar[frozenset[str]] = frozenset(
        {
            "step_width_m",
            "single_support_s",
            "double_support_s",
            "start_s",
            "stop_s",
            "swing_rise_s",
        }
    )
    #: Valid values of fields that take one of a few.
    _CHOICES: ClassVar[dict[str, tuple[Any, ...]]] = {
        "first_support": ("right", "left"),
        "double_support_order": (5, 6),
    }

    def __post_init__(self) -> None:
        if isinstance(self.steps, bool) or not isinstance(self.steps, int):
            raise ConfigError(f"steps={self.steps!r} must be an integer")
        _check_table(self, self._RANGES, self._POSITIVE)
        if self.swing_rise_s > self.single_support_s / 2 + 1e-12:
            raise ConfigError(
                f"swing_rise_s={self.swing_rise_s} is too long: valid is at most "
                f"single_support_s / 2 = {self.single_support_s / 2}"
            )
        if self.first_support not in self._CHOICES["first_support"]:
            raise ConfigError(
                f"first_support={self.first_support!r} is not valid: use 'right' or 'left'"
            )
        order = self.double_support_order
        if order not in self._CHOICES["double_support_order"] or isinstance(order, bool):
            raise ConfigError(
                f"double_support_order={self.double_support_order!r} is not valid: use 5 or 6"
            )
