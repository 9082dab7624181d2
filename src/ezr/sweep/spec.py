"""The sweep spec (a TOML file) and the walks it expands to.

A spec names a base configuration, the categories to compare (IAMR modes, robots,
stabilizers, simulation profiles) and one or more *studies*, each a set of axes::

    [sweep]
    name = "envelope"
    steps = 10
    modes = ["multibody", "euler", "zero"]

    [base]                        # optional: a config file and/or inline tables
    config = "paper.toml"         # relative to the spec
    [base.gait]
    foot_height_m = 0.04

    [[axis]]                      # a grid ...
    key = "gait.stride_m"
    start = 0.04
    stop = 0.18
    num = 8

    [[axis]]                      # ... linked keys, varied together ...
    keys = ["gait.single_support_s", "gait.double_support_s"]
    values = [[0.3, 0.1], [0.4, 0.2]]

    [[axis]]                      # ... or uniform random draws (``[sweep] samples``)
    key = "perturb.mass_scale"
    low = 0.8
    high = 1.2

An axis key is ``section.parameter`` of a configuration (``gait``, ``planner``,
``robot``, ``stabilizer``, ``simulation``) or ``perturb.<field>`` of
:class:`ezr.sim.perturb.Perturbation`. Several studies are ``[[study]]`` tables, each
with a ``name``, its ``[[study.axis]]`` and, optionally, its own ``steps``, ``modes``,
``robots``, ``stabilizers``, ``profiles``, ``samples`` and ``seed``. A study's walks are
the product of its categories, its grid axes and its random draws.

Every walk has an id: a hash of everything that sets it, the whole configuration it
resolves to (defaults included) and its perturbation. A rerun skips the ids already
done, so a changed spec runs only its new walks, and a walk named two ways (a default
value given explicitly, a range or a list) is one walk; new defaults make new walks.
The id does not cover ezr's code: after changing it, sweep into a new folder.

A spec is checked whole before any walk runs, in this order: the type of every table and
key (:func:`_check_spec`); its size, from the lengths of its lists alone (at most
:data:`MAX_WALKS` walks, an axis at most :data:`~ezr.sweep.axes.MAX_AXIS_VALUES`
values); then every value, an axis's perturbations against the perturbation's own
ranges. The sweep's and the studies' names name files: letters, digits, ``.``, ``_`` and
``-`` only (:func:`check_name`). ``[base]`` choices of robot, IAMR mode, stabilizer,
profile and steps are the categories' defaults; a list in ``[sweep]`` or a study that
leaves the base's choice out is refused, as it would replace it.
"""

from __future__ import annotations

import copy
import dataclasses
import functools
import hashlib
import itertools
import json
import re
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ezr.config_file import _SECTIONS, config_from_dict, read_toml
from ezr.errors import ConfigError
from ezr.params import IAMR_MODES
from ezr.params.loop import PROFILES, STABILIZERS
from ezr.robots import robot_names
from ezr.sim.perturb import Perturbation
from ezr.sweep.axes import Axis, _check_keys, _short, _where, axis_size, draws, parse_axis

__all__ = ["MAX_NAME_CHARS", "MAX_WALKS", "Axis", "Spec", "Study", "Walk", "check_name",
           "load_spec", "spec_from_dict"]  # fmt: skip

#: Most walks one spec may expand to, all studies together; counted from the sizes of
#: the categories and axes before anything is expanded.
MAX_WALKS = 100_000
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


@dataclass(frozen=True)
class Study:
    """A set of axes swept over every category combination.

    Attributes:
        name: the study's name (a column of the results, part of the figure names; see
            :func:`check_name`).
        axes: the axes, grid and random.
        modes: IAMR modes.
        robots: packaged robots.
        stabilizers: ``none`` and/or ``dcm``.
        profiles: ``ideal`` and/or ``hardware``.
        steps: the walk's number of steps (None: the base configuration's).
        samples: how many random draws of the random axes (0 without random axes).
        seed: seed of those draws.
    """

    name: str
    axes: tuple[Axis, ...]
    modes: tuple[str, ...]
    robots: tuple[str, ...]
    stabilizers: tuple[str, ...]
    profiles: tuple[str, ...]
    steps: int | None
    samples: int
    seed: int

    def __post_init__(self) -> None:
        check_name(self.name, "sweep spec study name")

    @property
    def size(self) -> int:
        """How many walks the study expands to (rows, counting shared walks each time)."""
        n = len(self.modes) * len(self.robots) * len(self.stabilizers) * len(self.profiles)
        for axis in self.axes:
            if not axis.random:
                n *= len(axis.values)
        return n * max(self.samples, 1)


@dataclass(frozen=True)
class Walk:
    """One walk of a sweep: what sets it, its labels and its id.

    Attributes:
        study: its study's name.
        robot: the robot.
        mode: the IAMR mode.
        stabilizer: the stabilizer.
        profile: the simulation profile.
        labels: the varied values, by axis key, in axis order.
        config: the configuration sections it overrides (``config_from_dict`` data).
        perturb: its perturbation's fields that differ from the default.
        id: a 16-hex-digit hash of the configuration ``config`` resolves to and of
            ``perturb`` (of ``config`` itself if it is invalid).
    """

    study: str
    robot: str
    mode: str
    stabilizer: str
    profile: str
    labels: dict[str, Any]
    config: dict[str, dict[str, Any]]
    perturb: dict[str, Any]
    id: str

    def payload(self) -> dict[str, Any]:
        """What a worker needs to run the walk (plain data)."""
        return {"id": self.id, "config": self.config, "perturb": self.perturb}


@dataclass(frozen=True)
class Spec:
    """A parsed sweep spec.

    Attributes:
        name: the sweep's name (see :func:`check_name`).
        base: the base configuration's sections (config file merged with inline tables),
            ``perturb`` included.
        studies: the studies.
        clean_tilt_deg: a walk is *clean* with no fall and no support foot tilting more
            than this [deg].
        source: the spec file (None for a spec built from a mapping).
    """

    name: str
    base: dict[str, dict[str, Any]]
    studies: tuple[Study, ...]
    clean_tilt_deg: float = 2.0
    source: Path | None = None

    def __post_init__(self) -> None:
        check_name(self.name, "sweep spec [sweep] name")
        total = sum(s.size for s in self.studies)
        if total > MAX_WALKS:
            raise ConfigError(f"sweep spec expands to {total} walks: at most {MAX_WALKS}")

    def walks(self) -> list[Walk]:
        """Every walk, study by study, in a fixed order (categories, then axes).

        Walks of different labels can be the same walk (one id): the nominal walk of
        several studies, a push of 0 N in every direction. Such a walk is run once.
        """
        return [w for study in self.studies for w in _expand(self, study)]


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


def _categories(
    merged: Mapping[str, Any], base: Mapping[str, Mapping[str, Any]], where: Callable[[str], str]
) -> dict[str, tuple[str, ...]]:
    """Each category's values: the spec's list, else the base's choice, else the default.

    A base choice that the spec's list leaves out is refused: it would be replaced.
    """
    out: dict[str, tuple[str, ...]] = {}
    for key, section, name, default, valid in _CATEGORIES:
        chosen = base.get(section, {}).get(name)
        if key not in merged:
            out[key] = (chosen if chosen is not None else default,)
            continue
        values = _string_list(merged[key], key, valid, where(key))
        if chosen is not None and chosen not in values:
            raise ConfigError(
                f"{_where(where(key), key)}={list(values)} leaves out [base.{section}] "
                f"{name}={chosen!r}: the base's choice would be replaced; add it to {key} "
                f"or remove it from the base"
            )
        out[key] = values
    return out


def _parse_study(
    data: Mapping[str, Any],
    defaults: Mapping[str, Any],
    base: Mapping[str, Mapping[str, Any]],
    context: str,
    name: str,
) -> Study:
    merged = {**defaults, **{k: v for k, v in data.items() if k != "axis"}}

    def where(key: str) -> str:  # a key of the study, else of [sweep]
        return context if context and key in data else "[sweep]"

    axes = tuple(
        parse_axis(a, f"{context} axis {i + 1}".strip()) for i, a in enumerate(data.get("axis", []))
    )
    keys = [k for a in axes for k in a.keys]
    for k in keys:
        if keys.count(k) > 1:
            raise ConfigError(f"{_where(context, 'axis')}: {k!r} is varied by two axes")
    random = [a for a in axes if a.random]
    samples = _integer(merged.get("samples", 0), "samples", 0, MAX_WALKS, where("samples"))
    if random and samples == 0:
        raise ConfigError(
            f"{_where(where('samples'), 'samples')}=0: the random axes "
            f"{', '.join(a.label for a in random)} need samples >= 1"
        )
    if samples and not random:
        raise ConfigError(f"{_where(where('samples'), 'samples')}={samples}: no axis has low/high")
    steps = merged.get("steps")
    if steps is not None:
        steps = _integer(steps, "steps", 2, 1000, where("steps"))
        chosen = base.get("gait", {}).get("steps")
        if chosen is not None and chosen != steps:
            raise ConfigError(
                f"{_where(where('steps'), 'steps')}={steps} disagrees with [base.gait] "
                f"steps={chosen!r}: the base's choice would be replaced; give one of them"
            )
    categories = _categories(merged, base, where)
    return Study(
        name=check_name(merged.get("name", name), _where(where("name"), "name")),
        axes=axes,
        **categories,
        steps=steps,
        samples=samples,
        seed=_integer(merged.get("seed", 0), "seed", 0, 2**32 - 1, where("seed")),
    )


def _base(data: Mapping[str, Any], root: Path | None) -> dict[str, dict[str, Any]]:
    base: dict[str, dict[str, Any]] = {}
    if "config" in data:
        path = Path(data["config"])
        if root is not None and not path.is_absolute():
            path = root / path
        what = "sweep spec [base] config"
        config = read_toml(path, what)
        _check_table(config, _CONFIG_SCHEMA, f"[base] config {str(path)!r}")
        base = {section: dict(values) for section, values in config.items()}
    for section in _CONFIG_SCHEMA:
        if section in data:
            base.setdefault(section, {}).update(data[section])
    config_from_dict({k: v for k, v in base.items() if k != "perturb"})  # or ConfigError
    Perturbation.from_dict(base.get("perturb", {}))
    return base


def spec_from_dict(data: Any, root: Path | None = None) -> Spec:
    """A :class:`Spec` from the spec's TOML data.

    The whole spec's types are checked first, then its size (at most :data:`MAX_WALKS`
    walks, each grid axis at most :data:`~ezr.sweep.axes.MAX_AXIS_VALUES` values) from
    the lengths alone, then every value, perturbations included: a spec is refused
    within a fraction of a second, before anything is expanded or run.

    Args:
        data: the parsed TOML.
        root: the folder a ``[base] config`` path is relative to.

    Raises:
        ConfigError: an unknown key, a value of the wrong type, an axis over a parameter
            that does not exist, an empty grid, an unknown mode, robot, stabilizer or
            profile, a name that cannot name files, a base choice the categories replace,
            too many walks, or an invalid base configuration or perturbation; the message
            names it.
    """
    _check_spec(data)
    sweep = data.get("sweep", {})
    name = check_name(sweep.get("name", "sweep"), "sweep spec [sweep] name")
    tilt = sweep.get("clean_tilt_deg", 2.0)
    if not 0 < tilt < 90:
        raise ConfigError(f"sweep spec [sweep] clean_tilt_deg={tilt!r} must be in (0, 90)")
    if "study" in data and "axis" in data:
        raise ConfigError(
            "sweep spec: top-level [[axis]] and [[study]] together; put the axes in studies"
        )
    defaults = {k: v for k, v in sweep.items() if k in _CATEGORY_KEYS}
    studies_data: list[Mapping[str, Any]] = data.get("study", [{"axis": data.get("axis", [])}])
    if not studies_data:
        raise ConfigError("sweep spec study must be a non-empty array of tables [[study]]")
    contexts = [_study_context(s, i) if "study" in data else "" for i, s in enumerate(studies_data)]
    total = sum(_count(s, defaults, c) for s, c in zip(studies_data, contexts, strict=True))
    if total > MAX_WALKS:
        raise ConfigError(
            f"sweep spec expands to {total} walks: at most {MAX_WALKS}; split it into "
            "several sweeps or use fewer values"
        )
    base = _base(data.get("base", {}), root)
    studies = tuple(
        _parse_study(s, defaults, base, c, name if not c else f"study{i + 1}")
        for i, (s, c) in enumerate(zip(studies_data, contexts, strict=True))
    )
    names = [s.name for s in studies]
    if len(set(names)) != len(names):
        raise ConfigError(f"sweep spec: study names {names} repeat")
    return Spec(name=name, base=base, studies=studies, clean_tilt_deg=float(tilt))


def load_spec(path: str | Path) -> Spec:
    """Read and check a sweep spec file (see ``examples/envelope.toml``).

    Raises:
        ConfigError: the file is missing or not valid TOML, or the spec is invalid.
    """
    path = Path(path)
    data = read_toml(path, "sweep spec")
    return dataclasses.replace(spec_from_dict(data, path.parent), source=path)


def walk_id(config: Mapping[str, Any], perturb: Mapping[str, Any]) -> str:
    """The id of the walk ``config`` and ``perturb`` set (16 hex digits).

    The hash is of the full configuration ``config`` resolves to; a configuration that
    is invalid (its walk a row with its error) is hashed as given.
    """
    try:
        key = json.dumps(config, sort_keys=True)
    except (TypeError, ValueError):  # not plain data: resolved each time
        resolved = _resolve(config)
    else:
        resolved = _resolved(key)
    text = json.dumps({"config": resolved, "perturb": perturb}, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _resolve(config: Mapping[str, Any]) -> Mapping[str, Any]:
    try:
        return config_from_dict(config).to_dict()
    except ConfigError:
        return {"invalid": config}


@functools.lru_cache(maxsize=4096)
def _resolved(config_json: str) -> Mapping[str, Any]:
    """:func:`_resolve` of a configuration given as JSON, kept for the walks that share it.

    The walks of a perturbation axis share their configuration: resolving (and checking)
    it once makes expanding such a sweep many times faster. Read only.
    """
    return _resolve(json.loads(config_json))


def _expand(spec: Spec, study: Study) -> list[Walk]:
    grids = [a for a in study.axes if not a.random]
    drawn = draws(study.axes, study.samples, study.seed)
    nominal = Perturbation().to_dict()
    walks = []
    categories = itertools.product(study.robots, study.modes, study.stabilizers, study.profiles)
    for robot, mode, stabilizer, profile in categories:
        for point in itertools.product(*(a.values for a in grids)):
            for draw in drawn:
                labels: dict[str, Any] = {}
                for axis, values in zip(grids, point, strict=True):
                    labels.update(zip(axis.keys, values, strict=True))
                labels.update(draw)
                sections = copy.deepcopy(spec.base)
                sections.setdefault("robot", {})["name"] = robot
                sections.setdefault("planner", {})["iamr_mode"] = mode
                sections.setdefault("stabilizer", {})["type"] = stabilizer
                sections.setdefault("simulation", {})["profile"] = profile
                if study.steps is not None:
                    sections.setdefault("gait", {})["steps"] = study.steps
                for key, value in labels.items():
                    section, _, name = key.partition(".")
                    sections.setdefault(section, {})[name] = value
                perturb = {k: v for k, v in sections.pop("perturb", {}).items() if nominal[k] != v}
                if "push_force_n" not in perturb:  # no push: its direction, time… are moot
                    perturb = {k: v for k, v in perturb.items() if not k.startswith("push_")}
                config = {k: v for k, v in sections.items() if v}
                walks.append(Walk(study.name, robot, mode, stabilizer, profile, labels,
                                  config, perturb, walk_id(config, perturb)))  # fmt: skip
    return walks
