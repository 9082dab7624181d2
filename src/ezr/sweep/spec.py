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
key (:func:`~ezr.sweep.schema._check_spec`); its size, from the lengths of its lists
alone (at most :data:`MAX_WALKS` walks, an axis at most
:data:`~ezr.sweep.axes.MAX_AXIS_VALUES` values); then every value, an axis's
perturbations against the perturbation's own ranges. The sweep's and the studies' names
name files: letters, digits, ``.``, ``_`` and ``-`` only
(:func:`~ezr.sweep.schema.check_name`). ``[base]`` choices of robot, IAMR mode,
stabilizer, profile and steps are the categories' defaults; a list in ``[sweep]`` or a
study that leaves the base's choice out is refused, as it would replace it.
"""

from __future__ import annotations

import copy
import dataclasses
import itertools
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ezr.config_file import config_from_dict, read_toml
from ezr.errors import ConfigError
from ezr.sim.perturb import Perturbation
from ezr.sweep.axes import Axis, _where, draws, parse_axis
from ezr.sweep.ids import walk_id
from ezr.sweep.schema import (
    _CATEGORIES,
    _CATEGORY_KEYS,
    _CONFIG_SCHEMA,
    MAX_NAME_CHARS,
    _check_spec,
    _check_table,
    _count,
    _integer,
    _string_list,
    _study_context,
    check_name,
)

__all__ = ["MAX_NAME_CHARS", "MAX_WALKS", "Axis", "Spec", "Study", "Walk", "check_name",
           "load_spec", "spec_from_dict"]  # fmt: skip

#: Most walks one spec may expand to, all studies together; counted from the sizes of
#: the categories and axes before anything is expanded.
MAX_WALKS = 100_000


@dataclass(frozen=True)
class Study:
    """A set of axes swept over every category combination.

    Attributes:
        name: the study's name (a column of the results, part of the figure names; see
            :func:`~ezr.sweep.schema.check_name`).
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
        name: the sweep's name (see :func:`~ezr.sweep.schema.check_name`).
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
