"""The walk: :class:`GaitParams` (``[gait]``)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar, Literal

from ezr.errors import ConfigError
from ezr.limits import MAX_DOUBLE_SUPPORT_S, _check_table

__all__ = ["MIN_LOAD_SHARE", "GaitParams", "rise_limit"]

#: The least share of the weight the feet carry anywhere in a single support with a
#: ``stance_rise``: g + z̈ ≥ this × g (:mod:`ezr.planning.height`).
MIN_LOAD_SHARE = 0.5
#: The height bump's second derivative: its least (at mid-phase) and its greatest (s ≈ 0.113).
_BUMP_DDB_MIN, _BUMP_DDB_MAX = -24.0, 19.2


def rise_limit(duration_s: float, gravity: float) -> tuple[float, float]:
    """The (lowest, highest) ``com_rise_m`` a single support of ``duration_s`` allows [m]."""
    room = (1.0 - MIN_LOAD_SHARE) * gravity * duration_s**2
    return -room / _BUMP_DDB_MAX, room / -_BUMP_DDB_MIN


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
        zmp_travel_m: how far the ZMP reference moves forward through each single support,
            heel to toe at a constant rate, from ``zmp_x_m − zmp_travel_m/2`` to
            ``zmp_x_m + zmp_travel_m/2`` [m]; 0 holds it at ``zmp_x_m`` (the paper's).
        foot_height_m: peak height of the swing foot's sole above the floor [m].
        toe_off_deg: how far the trailing sole pitches onto its toe before lift-off [deg]:
            its heel rises through the double support before the step, the toe edge
            staying on the floor, and the swing starts from there; 0 keeps the feet flat
            (the paper's).
        heel_strike_deg: how far the landing sole is pitched toe up at touch-down [deg]:
            it lands on its heel edge and rolls flat through the double support after;
            0 lands flat.
        swing_rise_s: time the swing foot takes to rise to ``foot_height_m`` after
            lift-off (and to come down before touch-down) [s]; at most half of
            ``single_support_s``.
        first_support: which foot supports the first step, ``"right"`` or ``"left"``.
        double_support_order: 5 (position, velocity and acceleration at both ends) or 6
            (also the point-mass ZMP at mid-phase on the midpoint of the two adjacent ZMP
            references).
        com_height_profile: the CoM height along a single support: ``constant``
            (``com_height_m`` throughout, the paper's) or ``stance_rise`` (rising by
            ``com_rise_m`` over the support foot and back, at ``com_height_m`` in every
            double support; :mod:`ezr.planning.height`).
        com_rise_m: the CoM's rise at mid single support above ``com_height_m`` with the
            ``stance_rise`` profile [m]; negative lowers it. At most ``g T² / 48`` for single
            supports of ``T`` (the feet keep half the weight).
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
    zmp_travel_m: float = 0.0
    foot_height_m: float = 0.04
    toe_off_deg: float = 0.0
    heel_strike_deg: float = 0.0
    swing_rise_s: float = 0.1
    first_support: Literal["right", "left"] = "right"
    double_support_order: int = 5
    com_height_profile: Literal["constant", "stance_rise"] = "constant"
    com_rise_m: float = 0.0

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
        "zmp_travel_m": (0.0, 2.0),
        "foot_height_m": (0.0, 0.5),
        "toe_off_deg": (0.0, 60.0),
        "heel_strike_deg": (0.0, 60.0),
        "com_rise_m": (-0.5, 0.5),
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
        "com_height_profile": ("constant", "stance_rise"),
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
        if self.com_height_profile not in self._CHOICES["com_height_profile"]:
            raise ConfigError(
                f"com_height_profile={self.com_height_profile!r} is not valid: use "
                "'constant' or 'stance_rise'"
            )

    def check_rise(self, duration_s: float, gravity: float) -> None:
        """Refuse a rise over a single support of ``duration_s`` that unloads the feet.

        Raises:
            ConfigError: the feet would carry less than :data:`MIN_LOAD_SHARE` of the weight.
        """
        rise = self.com_rise_m
        if self.com_height_profile == "constant" or rise == 0.0:
            return
        low, high = rise_limit(duration_s, gravity)
        if not low <= rise <= high:
            ddz = rise * (_BUMP_DDB_MIN if rise > 0 else _BUMP_DDB_MAX) / duration_s**2
            raise ConfigError(
                f"com_rise_m={rise} over a single support of {duration_s:g} s asks a vertical "
                f"CoM acceleration of {ddz:.3g} m/s²: the feet would carry less than "
                f"{MIN_LOAD_SHARE:g} of the weight; valid is {low:.4g} to {high:.4g} m at "
                "this timing"
            )

    def peak_com_height(self, com_height: float) -> float:
        """The highest CoM height of the single supports, at ``com_height`` between [m]."""
        if self.com_height_profile == "constant":
            return com_height
        return com_height + max(self.com_rise_m, 0.0)
