"""The limits every configuration is checked against, and the checks of one number.

Past a limit a :class:`~ezr.errors.ConfigError` names the parameter, the value and what
is valid (the documentation's Limits page says why each is what it is).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Collection, Mapping
from typing import Any

from ezr.errors import ConfigError

__all__ = [
    "MAX_DOUBLE_SUPPORT_S",
    "MAX_FOOTSTEPS",
    "MAX_FOOTSTEP_FILE_BYTES",
    "MAX_SAMPLES",
    "MAX_SHOOTING_ITER",
    "MAX_SINGLE_SUPPORT_OMEGA_T",
    "MIN_PHASE_SAMPLES",
    "MIN_RISE_SAMPLES",
]

#: Fewest control periods a phase (single, double, start and stop support) may last: a
#: phase must be resolved by the samples for its joins to be C² and its start and end
#: at rest.
MIN_PHASE_SAMPLES = 20
#: Fewest control periods of the swing foot's rise (and descent).
MIN_RISE_SAMPLES = 10
#: Most samples a planned walk may have (both ends included): about 5 kB of memory per
#: sample are needed from plan to simulation (396 MB peak for a 100-step `multibody` walk
#: of 61,801 samples, planned, checked and simulated), so this is about 2 GB at the peak.
MAX_SAMPLES = 400_000
#: Longest single support in units of the pendulum's time constant sqrt(z/g): beyond it
#: the shooting problem is too ill-conditioned (its sensitivity grows like e^(ωT)).
MAX_SINGLE_SUPPORT_OMEGA_T = 12.0
#: Most Newton iterations of one single support's shooting: it converges in under ten
#: where it converges at all (quadratically), so more only spends time on a walk that
#: will fail.
MAX_SHOOTING_ITER = 200
#: Longest double, start and stop support [s].
MAX_DOUBLE_SUPPORT_S = 100.0
#: Most steps (landings, single supports) of a footstep plan, as ``[gait] steps``: a
#: list holds at most this many footsteps and the two it starts standing on. A walk's
#: samples are limited by :data:`MAX_SAMPLES` too.
MAX_FOOTSTEPS = 1000
#: Largest footstep list read (CSV or TOML) [bytes]: 1 MiB, some twenty times a list of
#: :data:`MAX_FOOTSTEPS` rows.
MAX_FOOTSTEP_FILE_BYTES = 1 << 20


def _check_finite(name: str, value: float) -> None:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ConfigError(f"{name}={value!r} must be a number")
    if not math.isfinite(value):
        raise ConfigError(f"{name}={value!r} must be a finite number")


def _check_positive(name: str, value: float) -> None:
    _check_finite(name, value)
    if value <= 0.0:
        raise ConfigError(f"{name}={value!r} must be > 0")


def _check_range(name: str, value: float, low: float, high: float) -> None:
    _check_finite(name, value)
    if not low <= value <= high:
        raise ConfigError(f"{name}={value!r} is out of range: valid is [{low}, {high}]")


def _check_table(
    params: Any, ranges: Mapping[str, tuple[float, float]], positive: Collection[str] = ()
) -> None:
    """Check the fields of a parameter dataclass named in its tables, in field order.

    A field in ``positive`` must be > 0; one in ``ranges`` must lie in ``[low, high]``
    (with ``high = inf``: at least ``low``).
    """
    for f in dataclasses.fields(params):
        value = getattr(params, f.name)
        if f.name in positive:
            _check_positive(f.name, value)
        if f.name in ranges:
            low, high = ranges[f.name]
            if math.isinf(high):
                if value < low:
                    raise ConfigError(f"{f.name}={value!r} must be >= {low}")
            else:
                _check_range(f.name, value, low, high)
