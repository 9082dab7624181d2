"""Where the feet go: :class:`FootstepsParams` (``[footsteps]``) and the :class:`StepLimits`.

``[footsteps] walk`` chooses the footstep plan (:func:`ezr.planning.footstep_plan.footstep_plan`):
the straight walk of ``[gait]``, a generated walk (an arc, a turn in place, a side
step, a backward walk, a velocity command) or a footstep list read from a file. The
step limits are the robot's: every plan is checked against them before it is walked.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, ClassVar, Literal, get_args

from ezr.errors import ConfigError
from ezr.limits import _check_table

__all__ = ["DIRECTIONS", "WALKS", "FootstepsParams", "StepLimits", "WalkName"]

WalkName = Literal["straight", "arc", "turn_in_place", "sidestep", "backward", "velocity", "file"]
WALKS: tuple[str, ...] = get_args(WalkName)
DIRECTIONS: tuple[str, ...] = ("right", "left")

#: Valid ranges of the step limits, shared by :class:`StepLimits` and ``[footsteps]``.
_LIMIT_RANGES: dict[str, tuple[float, float]] = {
    "max_length_m": (0.0, 2.0),
    "min_width_m": (0.0, 2.0),
    "max_width_m": (0.0, 2.0),
    "max_yaw_deg": (0.0, 90.0),
    "min_gap_m": (0.0, 0.5),
}
_LIMIT_POSITIVE = frozenset({"max_length_m", "min_width_m", "max_width_m", "max_yaw_deg"})


def _check_widths(min_width_m: float, max_width_m: float) -> None:
    if min_width_m > max_width_m:
        raise ConfigError(
            f"min_width_m={min_width_m} is wider than max_width_m={max_width_m}: valid is "
            "min_width_m <= max_width_m"
        )


@dataclass(frozen=True)
class StepLimits:
    """How far one step may go: a robot's limits on consecutive footsteps.

    Every quantity is of the landing sole (the swing foot's new footstep) in the frame of
    the support sole (the other foot's last footstep), sole centers. The defaults are
    MARI-3's (foot 0.22 x 0.12 m, hip width 0.16 m, leg 0.59 m, default stride 0.08 m
    and step width 0.16 m); :func:`ezr.params.scaled_limits` scales them to another
    robot.

    * ``max_length_m = 0.2``: straight walks of MARI-3 reach strides of 0.22 m (0.24 m
      is out of the legs' reach at the default CoM height); 0.2 m keeps a margin for the
      lateral and turning steps, whose hip-to-sole distance is longer. 2.5 default
      strides.
    * ``min_width_m = 0.13``: the foot's width (0.12 m) and the gap (0.01 m): two
      parallel soles closer than this overlap or touch.
    * ``max_width_m = 0.30``: the hip width and 0.14 m (about a quarter of the leg's
      length) of lateral reach: a side step opens the feet to at most 0.30 m, about
      twice the default step width.
    * ``max_yaw_deg = 30``: the hip yaw joints turn the foot about 30° in one step
      comfortably (the pelvis takes the mean of the feet, so each hip sees about half);
      both the landing relative to the support sole and the swing foot's own turn from
      lift-off to touch-down are held to it.
    * ``min_gap_m = 0.01``: the soles' rectangles stay 1 cm apart at every landing and
      along the swing foot's path (a model without collision margins would otherwise
      let the feet graze).

    Attributes:
        max_length_m: largest forward or backward distance of the landing from the
            support sole, along the support sole's x axis [m].
        min_width_m: smallest lateral distance of the landing from the support sole,
            along the support sole's y axis toward the landing foot's own side [m].
        max_width_m: largest such lateral distance [m].
        max_yaw_deg: largest yaw change of the landing relative to the support sole,
            and of the swing foot from lift-off to landing [deg].
        min_gap_m: least distance between the two soles' rectangles (the robot's
            ``foot_length_m`` x ``foot_width_m``), at every landing and along the swing
            foot's path [m].
    """

    max_length_m: float = 0.2
    min_width_m: float = 0.13
    max_width_m: float = 0.30
    max_yaw_deg: float = 30.0
    min_gap_m: float = 0.01

    _RANGES: ClassVar[dict[str, tuple[float, float]]] = _LIMIT_RANGES
    _POSITIVE: ClassVar[frozenset[str]] = _LIMIT_POSITIVE

    def __post_init__(self) -> None:
        _check_table(self, self._RANGES, self._POSITIVE)
        _check_widths(self.min_width_m, self.max_width_m)


_DEFAULT_LIMITS = StepLimits()


@dataclass(frozen=True)
class FootstepsParams:
    """The footstep plan: which walk, its figures, and the robot's step limits.

    A plan is a list of footsteps (``docs/footsteps.md``): the two soles the robot
    stands on, the landings in order, the last two the soles it stops on. Every plan but
    ``straight`` is checked against the step limits before it is walked.

    Attributes:
        walk: ``straight`` (``[gait]``'s straight walk, the default), ``arc`` (a circle
            of ``radius_m`` through ``turn_deg``), ``turn_in_place`` (``turn_deg`` about
            the feet's midpoint), ``sidestep`` (``distance_m`` to ``direction``),
            ``backward`` (``distance_m`` back), ``velocity`` (the command ``vx_mps``,
            ``vy_mps``, ``wz_radps`` for ``duration_s``) or ``file`` (the footstep list
            ``file``).
        file: a footstep list, CSV or TOML (``docs/footsteps.md``); setting it makes
            ``walk`` ``file``. A relative path is relative to the current folder, but
            in a configuration file to that file's folder.
        radius_m: radius of the arc the feet's midpoint follows [m].
        turn_deg: heading change of ``arc`` and ``turn_in_place``, positive to the left
            (counter-clockwise seen from above) [deg].
        distance_m: how far ``sidestep`` and ``backward`` take the feet's midpoint [m].
        direction: side of ``sidestep``: ``right`` or ``left``.
        vx_mps: ``velocity``'s forward speed, in the heading frame [m/s].
        vy_mps: ``velocity``'s leftward speed, in the heading frame [m/s].
        wz_radps: ``velocity``'s turning rate, positive to the left [rad/s].
        duration_s: how long ``velocity``'s command lasts, before the closing step [s].
        max_length_m: step limit (:class:`StepLimits`): largest forward or backward
            distance of a landing from the support sole [m].
        min_width_m: step limit: smallest lateral distance of a landing from the support
            sole, toward its own side [m].
        max_width_m: step limit: largest such lateral distance [m].
        max_yaw_deg: step limit: largest yaw change of a landing relative to the support
            sole, and of the swing foot from lift-off to landing [deg].
        min_gap_m: step limit: least distance between the soles' rectangles [m].
    """

    walk: WalkName = "straight"
    file: str = ""
    radius_m: float = 0.6
    turn_deg: float = 90.0
    distance_m: float = 0.3
    direction: Literal["right", "left"] = "right"
    vx_mps: float = 0.1
    vy_mps: float = 0.0
    wz_radps: float = 0.0
    duration_s: float = 5.0
    max_length_m: float = _DEFAULT_LIMITS.max_length_m
    min_width_m: float = _DEFAULT_LIMITS.min_width_m
    max_width_m: float = _DEFAULT_LIMITS.max_width_m
    max_yaw_deg: float = _DEFAULT_LIMITS.max_yaw_deg
    min_gap_m: float = _DEFAULT_LIMITS.min_gap_m

    #: Valid range ``[low, high]`` of each field, checked in field order.
    _RANGES: ClassVar[dict[str, tuple[float, float]]] = {
        "radius_m": (0.0, 100.0),
        "turn_deg": (-3600.0, 3600.0),
        "distance_m": (0.0, 100.0),
        "vx_mps": (-2.0, 2.0),
        "vy_mps": (-2.0, 2.0),
        "wz_radps": (-3.0, 3.0),
        "duration_s": (0.0, 1000.0),
        **_LIMIT_RANGES,
    }
    #: Fields that must be > 0 (checked before their range).
    _POSITIVE: ClassVar[frozenset[str]] = frozenset(
        {"radius_m", "distance_m", "duration_s", *_LIMIT_POSITIVE}
    )
    #: Valid values of fields that take one of a few.
    _CHOICES: ClassVar[dict[str, tuple[Any, ...]]] = {"walk": WALKS, "direction": DIRECTIONS}

    def __post_init__(self) -> None:
        for name, choices in self._CHOICES.items():
            value = getattr(self, name)
            if not isinstance(value, str) or value not in choices:
                raise ConfigError(
                    f"[footsteps] {name}={value!r} is not valid: use one of {', '.join(choices)}"
                )
        if not isinstance(self.file, str):
            raise ConfigError(f"[footsteps] file={self.file!r} must be a path (a string)")
        if self.file and self.walk == "straight":
            object.__setattr__(self, "walk", "file")  # a footstep list given is walked
        if self.file and self.walk != "file":
            raise ConfigError(
                f"[footsteps] file={self.file!r} is given but walk={self.walk!r}: a "
                "footstep list is walked with walk='file'; remove one of them"
            )
        if self.walk == "file" and not self.file.strip():
            raise ConfigError(
                "[footsteps] walk='file' needs file: the path of a footstep list (CSV or TOML)"
            )
        _check_table(self, self._RANGES, self._POSITIVE)
        _check_widths(self.min_width_m, self.max_width_m)

    @property
    def limits(self) -> StepLimits:
        """The step limits of this section as a :class:`StepLimits`."""
        return StepLimits(**{f.name: getattr(self, f.name) for f in dataclasses.fields(StepLimits)})

    def with_limits(self, limits: StepLimits) -> FootstepsParams:
        """A copy with the step limits of ``limits`` (e.g. a robot's scaled ones)."""
        return dataclasses.replace(self, **dataclasses.asdict(limits))
