"""The sweep spec's schema and the checks of its values.

Every table of a spec (see :mod:`ezr.sweep.spec`), its keys and the kind of value each
takes, checked in one place before any value is read (:func:`_check_spec`); a spec's
size counted from the lengths of its lists alone (:func:`_count`); and the checks of
single values (:func:`check_name`, :func:`_string_list`, :func:`_integer`).
"""

from __future__ import annotations

import re
from collections.abc import Callable, Mapping, Sequence
from typing import Any

from ezr.config_file import _SECTIONS
from ezr.errors import ConfigError
from ezr.params import IAMR_MODES
from ezr.params.loop import PROFILES, STABILIZERS
from ezr.robots import robot_names
from ezr.sweep.axes import _check_keys, _short, _where, axis_size

__all__ = ["MAX_NAME_CHARS", "check_name"]

#: Longest sweep or study name: a study's name starts its figures' file names.
MAX_NAME_CHARS = 100
#: A sweep or study name: letters, digits, ``.``, ``_``, ``-``, starting with a letter
#: or a digit (so no path separator, no ``..``, no control character).
_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]*")

#: The category lists, the base parameter each one sets, and its built-in default.
_CATEGORIES: tuple[tuple[str, str, str, str, Sequence[str]], ...] = (
    ("robots", "robot", "name", "mari3", robot_names()),
    ("modes", "planner", "iamr_mode", "euler", IAMR_MODES),
    ("stabilizers", "stabilizer", "type", "none", STABILIZERS),
    ("profiles", "simulation", "profile", "ideal", PROFILES),
)

# The spec's schema: every table's keys and the kind of value each takes, checked in
# one place (:func:`_check_spec`) before any value is read.
_KINDS: dict[str, Callable[[Any], bool]] = {
    "a table": lambda v: isinstance(v, Mapping),
    "an array of tables": lambda v: isinstance(v, list) and all(isinstance(x, Mapping) for x in v),
    "a string": lambda v: isinstance(v, str),
    "an integer": lambda v: isinstance(v, int) and not isinstance(v, bool),
    "a number": lambda v: isinstance(v, int | float) and not isinstance(v, bool),
    "a list": lambda v: isinstance(v, list),
    "a list of strings": lambda v: isinstance(v, list) and all(isinstance(x, str) for x in v),
    "a name or a list of names": lambda v: isinstance(v, str) or (
        isinstance(v, list) and all(isinstance(x, str) for x in v)),
}  # fmt: skip
_CATEGORY_SCHEMA = {
    "steps": "an integer",
    **{key: "a name or a list of names" for key, *_ in _CATEGORIES},
    "samples": "an integer",
    "seed": "an integer",
}
_TOP_SCHEMA = {"sweep": "a table", "base": "a table", "axis": "an array of tables",
               "study": "an array of tables"}  # fmt: skip
_SWEEP_SCHEMA = {"name": "a string", **_CATEGORY_SCHEMA, "clean_tilt_deg": "a number"}
_STUDY_SCHEMA = {"name": "a string", "axis": "an array of tables", **_CATEGORY_SCHEMA}
_AXIS_SCHEMA = {
    "key": "a string", "keys": "a list of strings", "values": "a list", "start": "a number",
    "stop": "a number", "num": "an integer", "low": "a number", "high": "a number",
    "step": "a number",
}  # fmt: skip
_CONFIG_SCHEMA = {section: "a table" for section in (*_SECTIONS, "perturb")}
_BASE_SCHEMA = {"config": "a string", **_CONFIG_SCHEMA}
_CATEGORY_KEYS = tuple(_CATEGORY_SCHEMA)


def check_name(value: Any, where: str) -> str:
    """``value`` if it is a safe sweep or study name (it names files), else a ConfigError.

    Args:
        value: the name.
        where: what it is, for the message (``sweep spec [sweep] name``).

    Raises:
        ConfigError: not a string of 1 to :data:`MAX_NAME_CHARS` letters, digits, ``.``,
            ``_`` or ``-`` starting with a letter or digit (a path separator, ``..``, a
            NUL byte or any other control character is refused).
    """
    if not isinstance(value, str) or len(value) > MAX_NAME_CHARS or not _NAME.fullmatch(value):
        raise ConfigError(
            f"{where}={_short(value)} cannot name the sweep's files: use 1 to "
            f"{MAX_NAME_CHARS} letters, digits, '.', '_' or '-', starting with a letter "
            "or a digit"
        )
    return value


def _check_table(table: Any, schema: Mapping[str, str], context: str) -> None:
    """``table`` is a mapping with only ``schema``'s keys, each of its kind."""
    if not isinstance(table, Mapping):
        raise ConfigError(
            f"{_where(context, '')}must be a table, got {type(table).__name__} {_short(table)}"
        )
    _check_keys(table, tuple(schema), context)
    for key, kind in schema.items():
        if key in table and not _KINDS[kind](table[key]):
            raise ConfigError(f"{_where(context, key)}={_short(table[key])} must be {kind}")


def _study_context(data: Mapping[str, Any], index: int) -> str:
    name = data.get("name")
    safe = isinstance(name, str) and len(name) <= 40 and _NAME.fullmatch(name)
    return f"study {name if safe else index + 1}"


def _check_spec(data: Any) -> None:
    """The types of every table and key of a spec (the values' ranges come later)."""
    if not isinstance(data, Mapping):
        raise ConfigError(
            "sweep spec must be a table of [sweep], [base], [[axis]] and [[study]], got "
            f"{type(data).__name__} {_short(data)}"
        )
    _check_table(data, _TOP_SCHEMA, "")
    _check_table(data.get("sweep", {}), _SWEEP_SCHEMA, "[sweep]")
    _check_table(data.get("base", {}), _BASE_SCHEMA, "[base]")
    for i, axis in enumerate(data.get("axis", [])):
        _check_table(axis, _AXIS_SCHEMA, f"axis {i + 1}")
    for i, study in enumerate(data.get("study", [])):
        context = _study_context(study, i)
        _check_table(study, _STUDY_SCHEMA, context)
        for j, axis in enumerate(study.get("axis", [])):
            _check_table(axis, _AXIS_SCHEMA, f"{context} axis {j + 1}")


def _count(data: Mapping[str, Any], defaults: Mapping[str, Any], context: str) -> int:
    """Walks a study's table expands to, from its sizes alone (nothing expanded)."""
    merged = {**defaults, **data}
    n = 1
    for key, *_ in _CATEGORIES:
        value = merged.get(key)
        n *= len(value) if isinstance(value, list) else 1
    for i, axis in enumerate(data.get("axis", [])):
        n *= axis_size(axis, f"{context} axis {i + 1}".strip())
    return n * max(merged.get("samples", 0), 1)


def _string_list(value: Any, name: str, valid: Sequence[str], context: str) -> tuple[str, ...]:
    where = _where(context, name)
    if isinstance(value, str):
        value = [value]
    if not isinstance(value, list) or not value:
        raise ConfigError(f"{where}={_short(value)} must be a non-empty list of names")
    for item in value:
        if item not in valid:
            raise ConfigError(f"{where}: {_short(item)} is not valid; use {', '.join(valid)}")
    if len(set(value)) != len(value):
        raise ConfigError(f"{where}={_short(value)} has duplicates")
    return tuple(value)


def _integer(value: Any, name: str, low: int, high: int, context: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
        raise ConfigError(
            f"{_where(context, name)}={_short(value)} must be an integer in [{low}, {high}]"
        )
    return value
