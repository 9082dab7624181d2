"""The axes of a sweep spec: which parameter each varies, over which values.

An axis is a grid (``values = [...]``, or ``start``/``stop``/``num``), linked keys
varied together (``keys = [...]`` with one list of values per point) or uniform random
draws (``low``/``high``, optionally quantized by ``step``). Every value is checked
against the type of the parameter it sets; see :mod:`ezr.sweep.spec`.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ezr.config_file import _SECTIONS, _coerce
from ezr.errors import ConfigError
from ezr.params import Config
from ezr.sim.perturb import Perturbation

__all__ = ["MAX_AXIS_VALUES", "Axis", "axis_size", "draws", "parse_axis"]

#: Most values one grid axis may have (``values``, or ``num`` of ``start``/``stop``/``num``).
MAX_AXIS_VALUES = 10_000

_AXIS_KEYS = ("key", "keys", "values", "start", "stop", "num", "low", "high", "step")
#: Parameters a category list owns: an axis over them is refused.
_OWNED = {
    "robot.name": "robots",
    "planner.iamr_mode": "modes",
    "stabilizer.type": "stabilizers",
    "simulation.profile": "profiles",
}


def _tidy(value: float) -> float:
    """A float rounded to 12 significant digits (``linspace``'s 0.060000000000000005)."""
    return float(f"{value:.12g}")


@dataclass(frozen=True)
class Axis:
    """One varied quantity: one key, or several linked keys varied together.

    Attributes:
        keys: the parameters, ``section.name`` each.
        values: the grid, one tuple (a value per key) per point; empty for a random axis.
        low: a random axis's lower bound per key (None for a grid).
        high: its upper bound.
        step: its quantum (values are ``low + step·n``), 0 for none.
    """

    keys: tuple[str, ...]
    values: tuple[tuple[Any, ...], ...] = ()
    low: float | None = None
    high: float | None = None
    step: float = 0.0

    @property
    def label(self) -> str:
        """The keys joined by `` / `` (a linked axis), for figures."""
        return " / ".join(self.keys)

    @property
    def random(self) -> bool:
        """Whether the axis is drawn at random."""
        return self.low is not None


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 40 else f"{text[:20]}…({len(text)} characters)"


def _where(context: str, key: str) -> str:
    return f"sweep spec {context} {key}" if context else f"sweep spec {key}"


def _check_keys(table: Mapping[str, Any], valid: Sequence[str], context: str) -> None:
    for key in table:
        if key not in valid:
            raise ConfigError(
                f"{_where(context, repr(key))}: unknown key; valid are {', '.join(valid)}"
            )


@functools.cache
def _defaults() -> Config:
    return Config()


def _parameter_default(key: str, context: str) -> Any:
    """The default value of an axis key (its type), or a ConfigError naming the key."""
    section, _, name = key.partition(".")
    if not isinstance(key, str) or not name:
        raise ConfigError(
            f"{_where(context, 'key')}={key!r} is not a parameter: write section.name, "
            "e.g. gait.stride_m or perturb.mass_scale"
        )
    if key in _OWNED:
        raise ConfigError(
            f"{_where(context, 'key')}={key!r}: list the values in [sweep] {_OWNED[key]} "
            "instead of an axis"
        )
    if section == "perturb":
        fields = {f.name: f.default for f in dataclasses.fields(Perturbation)}
    elif section in _SECTIONS:
        values = getattr(_defaults(), section)
        fields = {f.name: getattr(values, f.name) for f in dataclasses.fields(values)}
    else:
        raise ConfigError(
            f"{_where(context, 'key')}={key!r} is not a parameter: no section {section!r}; "
            f"valid are {', '.join([*_SECTIONS, 'perturb'])}"
        )
    if name not in fields:
        raise ConfigError(
            f"{_where(context, 'key')}={key!r} is not a parameter: [{section}] has "
            f"{', '.join(sorted(fields))}"
        )
    return fields[name]


def _axis_value(key: str, value: Any, context: str) -> Any:
    """``value`` checked against the type of parameter ``key`` (integral floats → int)."""
    default = _parameter_default(key, context)
    section, _, name = key.partition(".")
    if isinstance(default, int) and not isinstance(default, bool) and isinstance(value, float):
        if value.is_integer():
            value = int(value)
    if isinstance(default, float) and isinstance(value, float):
        value = _tidy(value)
    if isinstance(default, tuple):
        raise ConfigError(f"{_where(context, 'key')}={key!r} cannot be varied: it is a matrix")
    value = _coerce(section, name, value, default)
    if section == "perturb":
        try:  # the perturbation's own checks, as for [base.perturb]: refused up front
            Perturbation.from_dict({name: value})
        except ConfigError as exc:
            raise ConfigError(f"{_where(context, 'values')}: {exc}") from None
    return value


def axis_size(data: Mapping[str, Any], context: str) -> int:
    """How many grid points an axis table gives (1 for a random axis), before parsing it.

    Only the table's ``values`` list or ``num`` are looked at, so that a spec too large
    to run is refused before any of it is expanded.

    Raises:
        ConfigError: the axis has more than :data:`MAX_AXIS_VALUES` values.
    """
    values = data.get("values")
    num = data.get("num")
    if isinstance(values, list):
        size, name = len(values), "values"
    elif isinstance(num, int) and not isinstance(num, bool):
        size, name = max(num, 0), "num"
    else:
        return 1
    if size > MAX_AXIS_VALUES:
        shown = f"{size} values" if name == "values" else f"{size}"
        raise ConfigError(
            f"{_where(context, name)}={shown}: an axis has at most {MAX_AXIS_VALUES} values"
        )
    return size


def parse_axis(data: Any, context: str) -> Axis:
    """An axis from its TOML table; ``context`` names it in errors (``study push axis 2``).

    Raises:
        ConfigError: an unknown key, a key that is not a parameter, an empty or repeating
            grid, or a value of the wrong type.
    """
    if not isinstance(data, Mapping):
        raise ConfigError(f"{_where(context, '')}must be a table with key and values")
    _check_keys(data, _AXIS_KEYS, context)
    axis_size(data, context)
    if ("key" in data) == ("keys" in data):
        raise ConfigError(f"{_where(context, '')}needs exactly one of key or keys")
    keys = [data["key"]] if "key" in data else data["keys"]
    if not isinstance(keys, list) or not keys or not all(isinstance(k, str) for k in keys):
        raise ConfigError(f"{_where(context, 'keys')}={keys!r} must be a list of parameters")
    label = "/".join(keys)
    context = f"{context} ({label})"
    for key in keys:
        _parameter_default(key, context)
    kinds = [k for k in ("values", "start", "low") if k in data]
    if len(kinds) != 1:
        raise ConfigError(
            f"{_where(context, '')}needs exactly one of values = [...], start/stop/num or low/high"
        )
    linked = "keys" in data
    if "values" in data:
        values = data["values"]
        if not isinstance(values, list):
            raise ConfigError(f"{_where(context, 'values')}={values!r} must be a list")
        if not values:
            raise ConfigError(f"{_where(context, 'values')}=[] is empty: give at least one value")
        points = []
        for v in values:
            row = v if linked else [v]
            if not isinstance(row, list) or len(row) != len(keys):
                raise ConfigError(
                    f"{_where(context, 'values')}: {_short(v)} must be a list of {len(keys)} "
                    "values, one per key"
                )
            pairs = zip(keys, row, strict=True)
            points.append(tuple(_axis_value(k, x, context) for k, x in pairs))
        if len(set(points)) != len(points):
            raise ConfigError(f"{_where(context, 'values')}={_short(values)} has a repeated value")
        return Axis(tuple(keys), tuple(points))
    if linked:
        raise ConfigError(f"{_where(context, '')}linked keys take values = [[...], ...] only")
    key = keys[0]
    if "start" in data:
        for name in ("stop", "num"):
            if name not in data:
                raise ConfigError(f"{_where(context, '')}start needs stop and num")
        num = data["num"]
        if isinstance(num, bool) or not isinstance(num, int) or num < 1:
            raise ConfigError(
                f"{_where(context, 'num')}={num!r} is empty: num must be an integer >= 1"
            )
        start, stop = data["start"], data["stop"]
        for name, v in (("start", start), ("stop", stop)):
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
                raise ConfigError(f"{_where(context, name)}={v!r} must be a finite number")
        grid = [(_axis_value(key, float(v), context),) for v in np.linspace(start, stop, num)]
        if len(set(grid)) != len(grid):
            raise ConfigError(f"{_where(context, 'num')}={num} repeats values (start = stop?)")
        return Axis((key,), tuple(grid))
    if "high" not in data:
        raise ConfigError(f"{_where(context, '')}low needs high")
    low, high, step = data["low"], data["high"], data.get("step", 0.0)
    for name, v in (("low", low), ("high", high), ("step", step)):
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            raise ConfigError(f"{_where(context, name)}={v!r} must be a finite number")
    if not low < high or step < 0:
        raise ConfigError(f"{_where(context, '')}needs low < high and step >= 0")
    _axis_value(key, float(low), context)  # every draw lies in [low, high]: check both
    _axis_value(key, float(high), context)
    return Axis((key,), (), float(low), float(high), float(step))


def draws(axes: Sequence[Axis], samples: int, seed: int) -> list[dict[str, Any]]:
    """The random axes' values: ``samples`` draws, seeded (one empty draw without any)."""
    random = [a for a in axes if a.random]
    if not random:
        return [{}]
    rng = np.random.default_rng(seed)
    u = rng.uniform(size=(samples, len(random)))
    draws = []
    for row in u:
        draw = {}
        for axis, x in zip(random, row, strict=True):
            assert axis.low is not None and axis.high is not None
            value = axis.low + x * (axis.high - axis.low)
            if axis.step > 0:  # the nearest quantum, but never past high
                top = math.floor((axis.high - axis.low) / axis.step + 1e-9)
                value = axis.low + axis.step * min(round((value - axis.low) / axis.step), top)
            draw[axis.keys[0]] = _axis_value(axis.keys[0], _tidy(value), "random draw")
        draws.append(draw)
    return draws
