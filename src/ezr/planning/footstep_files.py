"""Footstep lists in files: CSV or TOML in, CSV out.

A CSV list has a header row naming its columns, in any order: ``foot,x_m,y_m,yaw_deg``
(required) and ``single_support_s,double_support_s`` (optional; an empty cell takes the
gait's); then one row per footstep (:mod:`~ezr.planning.footstep_list`: the standing
left and right soles, the landings, the last two the soles it stops on). Blank lines
and lines starting with ``#`` are skipped. A TOML list is an array of ``[[step]]``
tables with the same keys (a duration left out takes the gait's). Every bad value is
refused naming the file, the footstep (1-based, the header and comments not counted),
the column and what is valid.
"""

from __future__ import annotations

import csv
import io
import math
import tomllib
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

from ezr.errors import ConfigError
from ezr.io import atomic_path, read_regular
from ezr.limits import MAX_FOOTSTEP_FILE_BYTES, MAX_FOOTSTEPS
from ezr.planning.footstep_list import FEET, Footstep, FootstepPlan

__all__ = ["COLUMNS", "REQUIRED", "TOML_TABLE", "read_footsteps", "write_footsteps_csv"]

#: The columns (CSV) and keys (TOML) of a footstep, the first four required.
COLUMNS = ("foot", "x_m", "y_m", "yaw_deg", "single_support_s", "double_support_s")
REQUIRED = COLUMNS[:4]
#: The TOML array of tables that holds the footsteps: ``[[step]]``.
TOML_TABLE = "step"


def _short(value: str) -> str:
    return repr(value) if len(value) <= 60 else f"{value[:30]!r}…({len(value)} characters)"


def _read_text(path: Path, name: str) -> str:
    """The file's text: a regular file of at most MAX_FOOTSTEP_FILE_BYTES, UTF-8."""
    raw = read_regular(path, name, MAX_FOOTSTEP_FILE_BYTES, "a CSV or TOML footstep list")
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{name} is not UTF-8 text: {exc}") from None


def _number(where: str, value: Any, optional: bool) -> float | None:
    """A CSV cell's number (a string; None if empty and optional) or a TOML number."""
    if isinstance(value, str):
        text = value.strip()
        if not text:
            if optional:
                return None
            raise ConfigError(f"{where}: the cell is empty: a number is needed")
        try:
            number = float(text)
        except ValueError:
            raise ConfigError(f"{where}: {_short(text)} is not a number") from None
    elif isinstance(value, int | float) and not isinstance(value, bool):
        try:
            number = float(value)
        except OverflowError:
            raise ConfigError(f"{where}: {value:.3g} is too large for a number") from None
    else:
        raise ConfigError(f"{where}: {value!r:.40} is not a number")
    if not math.isfinite(number):
        raise ConfigError(f"{where}: {value!r} must be a finite number")
    return number


def _footstep(where: str, values: Mapping[str, Any], label: str) -> Footstep:
    """One footstep from its CSV cells (strings) or TOML keys; ``label``: column or key."""
    foot = values["foot"]
    foot = foot.strip() if isinstance(foot, str) else foot
    if foot not in FEET:
        raise ConfigError(f"{where}, {label} foot: {foot!r:.40} is not valid: use left or right")
    numbers = {
        c: _number(f"{where}, {label} {c}", values[c], c not in REQUIRED)
        for c in COLUMNS[1:]
        if c in values
    }
    try:
        return Footstep(foot, **numbers)  # type: ignore[arg-type]
    except ConfigError as exc:
        raise ConfigError(f"{where}: {exc}") from None


def _too_many(n: int) -> ConfigError:
    return ConfigError(
        f"footstep {n}: the list is too long: at most {MAX_FOOTSTEPS + 2} footsteps (the 2 "
        f"standing soles and {MAX_FOOTSTEPS} steps)"
    )


def _csv_rows(text: str) -> Iterator[tuple[int, list[str]]]:
    """(line number, cells) of every line that is not blank or a comment."""
    for number, line in enumerate(text.splitlines(), start=1):
        if line.strip() and not line.lstrip().startswith("#"):
            yield number, [cell.strip() for cell in next(csv.reader([line]))]


def _read_csv(text: str) -> list[Footstep]:
    rows = _csv_rows(text)
    header_line, header = next(rows, (0, []))
    if not header:
        raise ConfigError(
            f"has no header row: the first line names the columns, {','.join(REQUIRED)}"
        )
    for column in header:
        if column not in COLUMNS:
            raise ConfigError(
                f"line {header_line}: unknown column {_short(column)}: valid are "
                f"{', '.join(COLUMNS)}"
            )
        if header.count(column) > 1:
            raise ConfigError(f"line {header_line}: column {column} is named twice")
    missing = [c for c in REQUIRED if c not in header]
    if missing:
        raise ConfigError(
            f"line {header_line}: the header lacks column {missing[0]} (needed: "
            f"{', '.join(REQUIRED)})"
        )
    out = []
    for n, (line, cells) in enumerate(rows, start=1):
        if n > MAX_FOOTSTEPS + 2:
            raise _too_many(n)
        where = f"footstep {n} (line {line})"
        if len(cells) != len(header):
            raise ConfigError(f"{where}: {len(cells)} cells for the header's {len(header)} columns")
        out.append(_footstep(where, dict(zip(header, cells, strict=True)), "column"))
    return out


def _read_toml(text: str) -> list[Footstep]:
    try:
        data = tomllib.loads(text)
    except (tomllib.TOMLDecodeError, ValueError, RecursionError) as exc:
        raise ConfigError(f"is not valid TOML: {exc}") from None
    for key in data:
        if key != TOML_TABLE:
            raise ConfigError(
                f"unknown key or table {_short(key)}: a footstep list holds "
                f"[[{TOML_TABLE}]] tables only"
            )
    tables = data.get(TOML_TABLE)
    if not isinstance(tables, list) or not all(isinstance(t, dict) for t in tables):
        raise ConfigError(f"holds no [[{TOML_TABLE}]] tables: give one per footstep")
    out = []
    for n, table in enumerate(tables, start=1):
        if n > MAX_FOOTSTEPS + 2:
            raise _too_many(n)
        where = f"footstep {n} ([[{TOML_TABLE}]] {n})"
        for key in table:
            if key not in COLUMNS:
                raise ConfigError(
                    f"{where}: unknown key {_short(key)}: valid are {', '.join(COLUMNS)}"
                )
        missing = [c for c in REQUIRED if c not in table]
        if missing:
            raise ConfigError(
                f"{where}: key {missing[0]} is missing (needed: {', '.join(REQUIRED)})"
            )
        for key in COLUMNS[1:]:
            if isinstance(table.get(key), str):
                raise ConfigError(
                    f"{where}, key {key}: {_short(table[key])} is a string: write a number"
                )
        out.append(_footstep(where, table, "key"))
    return out


def read_footsteps(path: str | Path) -> FootstepPlan:
    """Read a footstep list, CSV (``.csv``) or TOML (``.toml``) (module docstring).

    Only a regular file of at most :data:`~ezr.limits.MAX_FOOTSTEP_FILE_BYTES` is read,
    as UTF-8 text.

    Raises:
        ConfigError: the file is missing, unreadable, too large, not UTF-8 or of
            another format; a column or key is unknown, missing or of a bad value; or
            the footsteps do not make a plan (the first two not left then right, the
            landings not alternating, fewer than 2 or more than
            :data:`~ezr.limits.MAX_FOOTSTEPS` of them). The message names the file and
            the footstep.
    """
    path = Path(path)
    text = str(path)  # a long path keeps its end, the file's name
    name = f"footstep list {text!r}" if len(text) <= 160 else f"footstep list '…{text[-120:]}'"
    suffix = path.suffix.lower()
    if suffix not in (".csv", ".toml"):
        raise ConfigError(f"{name} has suffix {suffix or '(none)'!r}: give a .csv or .toml file")
    content = _read_text(path, name)
    try:
        rows = _read_csv(content) if suffix == ".csv" else _read_toml(content)
        return FootstepPlan(tuple(rows))
    except ConfigError as exc:
        raise ConfigError(f"{name}: {exc}") from None


def _cell(value: float | None) -> str:
    return "" if value is None else repr(float(value))


def write_footsteps_csv(plan: FootstepPlan, path: str | Path) -> Path:
    """Write a plan as a CSV footstep list (every column; the file appears whole or not).

    Numbers are written in full (``repr``), so :func:`read_footsteps` gives back the
    same plan.

    Returns:
        The path written.
    """
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(COLUMNS)
    for row in plan.rows:
        writer.writerow([row.foot, _cell(row.x_m), _cell(row.y_m), _cell(row.yaw_deg),
                         _cell(row.single_support_s), _cell(row.double_support_s)])  # fmt: skip
    target = Path(path)
    with atomic_path(target) as tmp:
        tmp.write_text(buffer.getvalue(), encoding="utf-8")
    return target
