"""Parameters from TOML files and nested mappings, checked key by key.

Unknown sections and keys, values of the wrong type and numbers too large for a float are
refused with a :class:`~ezr.errors.ConfigError` naming ``[section] key``; the values then
go through the parameter classes' own checks (:mod:`ezr.params`).
"""

from __future__ import annotations

import dataclasses
import tomllib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ezr.errors import ConfigError
from ezr.io import read_regular
from ezr.params import (
    Config,
    FootstepsParams,
    GaitParams,
    PlannerParams,
    RobotParams,
    SimulationParams,
    StabilizerParams,
)
from ezr.robots.registry import get_robot

__all__ = ["config_from_dict", "load_config", "read_toml"]

_SECTIONS: dict[str, type] = {
    "robot": RobotParams,
    "gait": GaitParams,
    "footsteps": FootstepsParams,
    "planner": PlannerParams,
    "stabilizer": StabilizerParams,
    "simulation": SimulationParams,
}


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 40 else f"{text[:20]}…({len(text)} characters)"


#: Largest magnitude of an integer parameter without a range of its own below.
MAX_INT = 10**9
#: Integer parameters whose own valid range (their class's check) is not the generic
#: ``[-MAX_INT, MAX_INT]``: ``(section, key) -> (low, high)``, both included.
_INT_RANGES: dict[tuple[str, str], tuple[int, int]] = {
    ("simulation", "seed"): (0, 2**32 - 1),  # SimulationParams: 0 <= seed < 2**32
}


def _coerce(section: str, key: str, value: Any, default: Any) -> Any:
    where = f"[{section}] {key}"
    if isinstance(default, bool) or isinstance(value, bool):
        if type(value) is not type(default):
            raise ConfigError(
                f"{where}={value!r} has the wrong type: expected {type(default).__name__}"
            )
        return value
    if isinstance(default, int) and not isinstance(default, bool):
        if not isinstance(value, int):
            raise ConfigError(f"{where}={_short(value)} has the wrong type: expected an integer")
        low, high = _INT_RANGES.get((section, key), (-MAX_INT, MAX_INT))
        if not low <= value <= high:
            raise ConfigError(f"{where}={_short(value)} is out of range: valid is [{low}, {high}]")
        return value
    if isinstance(default, float):
        if not isinstance(value, int | float):
            raise ConfigError(f"{where}={value!r} has the wrong type: expected a number")
        try:
            return float(value)
        except OverflowError:
            raise ConfigError(f"{where}={_short(value)} is too large for a number") from None
    if isinstance(default, str):
        if not isinstance(value, str):
            raise ConfigError(f"{where}={value!r} has the wrong type: expected a string")
        return value
    if isinstance(default, tuple):
        arr = np.asarray(value, dtype=object)
        if arr.shape != (3, 3) or not all(
            isinstance(v, int | float) and not isinstance(v, bool) for v in arr.ravel()
        ):
            raise ConfigError(
                f"{where}={value!r} has the wrong type: expected a 3x3 array of numbers"
            )
        try:
            return tuple(tuple(float(v) for v in row) for row in value)
        except OverflowError:
            raise ConfigError(f"{where} has a value too large for a number") from None
    raise ConfigError(f"{where} cannot be set from a file")  # pragma: no cover


def config_from_dict(data: Mapping[str, Any], base: Config | None = None) -> Config:
    """Build a :class:`Config` from nested mappings, rejecting unknown keys and bad types.

    Args:
        data: ``{"robot": {...}, "gait": {...}, "planner": {...}}``; every section and key
            is optional.
        base: the configuration the values override (default: the built-in defaults).
    """
    robot = data.get("robot")
    name = robot.get("name") if isinstance(robot, Mapping) else None
    if name is not None and not isinstance(name, str):
        raise ConfigError(f"[robot] name={name!r} has the wrong type: expected a string")
    if base is None:
        # A named robot brings its figures and the default gait scaled to it.
        base = Config() if name is None else get_robot(name).config()
    elif name is not None:
        base = dataclasses.replace(base, robot=get_robot(name).params())
    sections: dict[str, Any] = {}
    for section, values in data.items():
        if section not in _SECTIONS:
            raise ConfigError(
                f"unknown section [{section}]: valid sections are {', '.join(_SECTIONS)}"
            )
        if not isinstance(values, Mapping):
            raise ConfigError(f"[{section}] must be a table of parameters")
        current = getattr(base, section)
        names = {f.name for f in dataclasses.fields(current)}
        checked = {}
        for key, value in values.items():
            if key not in names:
                raise ConfigError(
                    f"unknown parameter [{section}] {key}: valid are {', '.join(sorted(names))}"
                )
            checked[key] = _coerce(section, key, value, getattr(current, key))
        sections[section] = dataclasses.replace(current, **checked)
    return dataclasses.replace(base, **sections)


def read_toml(path: str | Path, what: str = "config file") -> dict[str, Any]:
    """The data of a TOML file of at most :data:`MAX_TOML_BYTES`; ``what`` names it in errors.

    Only a regular file is read (not a device such as ``/dev/zero``, a pipe or a folder),
    and never more than :data:`MAX_TOML_BYTES` + 1 bytes of it.

    Raises:
        ConfigError: the file is missing, not a regular file, larger than
            :data:`MAX_TOML_BYTES`, unreadable, not UTF-8 or not valid TOML.
    """
    path = Path(path)
    name = f"{what} {_short(str(path))}"
    raw = read_regular(path, name, MAX_TOML_BYTES, "a TOML file")
    try:
        return tomllib.loads(raw.decode("utf-8"))
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{name} is not UTF-8 text: {exc}") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{name} is not valid TOML: {exc}") from None
    except (ValueError, RecursionError) as exc:  # e.g. an integer of over 4300 digits
        raise ConfigError(f"{name} cannot be parsed: {exc}") from None


#: Largest TOML file :func:`read_toml` reads (a spec or configuration) [bytes]: 1 MiB.
MAX_TOML_BYTES = 1 << 20


def load_config(path: str | Path, base: Config | None = None) -> Config:
    """Load a TOML configuration file (see ``examples/paper.toml``).

    A relative ``[footsteps] file`` is taken relative to the configuration file's folder
    (``examples/walks/s_curve.toml`` names ``s_curve.csv`` beside it).

    Raises:
        ConfigError: the file is missing or not valid TOML, or a key is unknown, of the
            wrong type or out of range.
    """
    data = read_toml(path)
    footsteps = data.get("footsteps")
    if isinstance(footsteps, dict):
        file = footsteps.get("file")
        if isinstance(file, str) and file.strip() and not Path(file).is_absolute():
            data["footsteps"] = {**footsteps, "file": str(Path(path).parent / file)}
    return config_from_dict(data, base)
