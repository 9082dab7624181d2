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
"""

from __future__ import annotations

import copy
import dataclasses
import hashlib
import itertools
import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ezr.config_file import _SECTIONS, config_from_dict, read_toml
from ezr.control.params import PROFILES, STABILIZERS
from ezr.errors import ConfigError
from ezr.params import IAMR_MODES
from ezr.robots import robot_names
from ezr.sim.perturb import Perturbation
from ezr.sweep.axes import Axis, _check_keys, _where, draws, parse_axis

__all__ = ["Axis", "Spec", "Study", "Walk", "load_spec", "spec_from_dict"]

#: Keys a spec may have at its top level, in ``[sweep]``, in a study and in an axis.
_TOP_KEYS = ("sweep", "base", "axis", "study")
_CATEGORY_KEYS = ("steps", "modes", "robots", "stabilizers", "profiles", "samples", "seed")
_SWEEP_KEYS = ("name", *_CATEGORY_KEYS, "clean_tilt_deg")
_STUDY_KEYS = ("name", "axis", *_CATEGORY_KEYS)
#: Most walks one spec may expand to.
MAX_WALKS = 1_000_000


@dataclass(frozen=True)
class Study:
    """A set of axes swept over every category combination.

    Attributes:
        name: the study's name (a column of the results, part of the figure names).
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
        name: the sweep's name.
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

    def walks(self) -> list[Walk]:
        """Every walk, study by study, in a fixed order (categories, then axes).

        Walks of different labels can be the same walk (one id): the nominal walk of
        several studies, a push of 0 N in every direction. Such a walk is run once.
        """
        return [w for study in self.studies for w in _expand(self, study)]


def _string_list(value: Any, name: str, valid: Sequence[str], context: str) -> tuple[str, ...]:
    where = _where(context, name)
    if isinstance(value, str):
        value = [value]
    if not isinstance(value, list) or not value:
        raise ConfigError(f"{where}={value!r} must be a non-empty list of names")
    for item in value:
        if item not in valid:
            raise ConfigError(f"{where}: {item!r} is not valid; use {', '.join(valid)}")
    if len(set(value)) != len(value):
        raise ConfigError(f"{where}={value!r} has duplicates")
    return tuple(value)


def _integer(value: Any, name: str, low: int, context: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= 10**9:
        raise ConfigError(f"{_where(context, name)}={value!r} must be an integer >= {low}")
    return value


def _parse_study(
    data: Mapping[str, Any], defaults: Mapping[str, Any], context: str, name: str
) -> Study:
    merged = {**defaults, **{k: v for k, v in data.items() if k != "axis"}}
    axes_data = data.get("axis", [])
    if not isinstance(axes_data, list):
        raise ConfigError(f"{_where(context, 'axis')} must be an array of tables [[axis]]")
    axes = tuple(parse_axis(a, f"{context} axis {i + 1}") for i, a in enumerate(axes_data))
    keys = [k for a in axes for k in a.keys]
    for k in keys:
        if keys.count(k) > 1:
            raise ConfigError(f"{_where(context, 'axis')}: {k!r} is varied by two axes")
    random = [a for a in axes if a.random]
    samples = _integer(merged.get("samples", 0), "samples", 0, context)
    if random and samples == 0:
        raise ConfigError(
            f"{_where(context, 'samples')}=0: the random axes "
            f"{', '.join(a.label for a in random)} need samples >= 1"
        )
    if samples and not random:
        raise ConfigError(f"{_where(context, 'samples')}={samples}: no axis has low/high")
    steps = merged.get("steps")
    return Study(
        name=str(merged.get("name", name)),
        axes=axes,
        modes=_string_list(merged.get("modes", ["euler"]), "modes", IAMR_MODES, context),
        robots=_string_list(merged.get("robots", ["mari3"]), "robots", robot_names(), context),
        stabilizers=_string_list(
            merged.get("stabilizers", ["none"]), "stabilizers", STABILIZERS, context
        ),
        profiles=_string_list(merged.get("profiles", ["ideal"]), "profiles", PROFILES, context),
        steps=None if steps is None else _integer(steps, "steps", 2, context),
        samples=samples,
        seed=_integer(merged.get("seed", 0), "seed", 0, context),
    )


def _base(data: Any, root: Path | None) -> dict[str, dict[str, Any]]:
    if data is None:
        return {}
    if not isinstance(data, Mapping):
        raise ConfigError("sweep spec [base] must be a table")
    _check_keys(data, ("config", *_SECTIONS, "perturb"), "[base]")
    base: dict[str, dict[str, Any]] = {}
    if "config" in data:
        path = Path(data["config"])
        if root is not None and not path.is_absolute():
            path = root / path
        base = read_toml(path, "sweep spec [base] config")
    for section in (*_SECTIONS, "perturb"):
        if section in data:
            if not isinstance(data[section], Mapping):
                raise ConfigError(f"sweep spec [base.{section}] must be a table")
            base.setdefault(section, {}).update(data[section])
    config_from_dict({k: v for k, v in base.items() if k != "perturb"})  # or ConfigError
    Perturbation.from_dict(base.get("perturb", {}))
    return base


def spec_from_dict(data: Mapping[str, Any], root: Path | None = None) -> Spec:
    """A :class:`Spec` from the spec's TOML data.

    Args:
        data: the parsed TOML.
        root: the folder a ``[base] config`` path is relative to.

    Raises:
        ConfigError: an unknown key, an axis over a parameter that does not exist, an
            empty grid, a value of the wrong type, an unknown mode, robot, stabilizer or
            profile, or an invalid base configuration; the message names it.
    """
    _check_keys(data, _TOP_KEYS, "")
    sweep = data.get("sweep", {})
    if not isinstance(sweep, Mapping):
        raise ConfigError("sweep spec [sweep] must be a table")
    _check_keys(sweep, _SWEEP_KEYS, "[sweep]")
    name = sweep.get("name", "sweep")
    if not isinstance(name, str) or not name.strip():
        raise ConfigError(f"sweep spec [sweep] name={name!r} must be a non-empty string")
    tilt = sweep.get("clean_tilt_deg", 2.0)
    if isinstance(tilt, bool) or not isinstance(tilt, int | float) or not 0 < tilt < 90:
        raise ConfigError(f"sweep spec [sweep] clean_tilt_deg={tilt!r} must be in (0, 90)")
    base = _base(data.get("base"), root)
    defaults = {k: v for k, v in sweep.items() if k in _CATEGORY_KEYS}
    if "study" in data and "axis" in data:
        raise ConfigError(
            "sweep spec: top-level [[axis]] and [[study]] together; put the axes in studies"
        )
    studies_data = data.get("study")
    studies: tuple[Study, ...]
    if studies_data is None:
        studies = (_parse_study({"axis": data.get("axis", [])}, defaults, "", name),)
    else:
        if not isinstance(studies_data, list) or not studies_data:
            raise ConfigError("sweep spec study must be a non-empty array of tables [[study]]")
        parsed = []
        for i, s in enumerate(studies_data):
            if not isinstance(s, Mapping):
                raise ConfigError(f"sweep spec study {i + 1} must be a table")
            context = f"study {s.get('name', i + 1)!s}"
            _check_keys(s, _STUDY_KEYS, context)
            parsed.append(_parse_study(s, defaults, context, f"study{i + 1}"))
        studies = tuple(parsed)
        names = [s.name for s in studies]
        if len(set(names)) != len(names):
            raise ConfigError(f"sweep spec: study names {names} repeat")
    spec = Spec(name=name, base=base, studies=studies, clean_tilt_deg=float(tilt))
    total = sum(_count(s) for s in studies)
    if total > MAX_WALKS:
        raise ConfigError(f"sweep spec expands to {total} walks: at most {MAX_WALKS} allowed")
    return spec


def load_spec(path: str | Path) -> Spec:
    """Read and check a sweep spec file (see ``examples/envelope.toml``).

    Raises:
        ConfigError: the file is missing or not valid TOML, or the spec is invalid.
    """
    path = Path(path)
    data = read_toml(path, "sweep spec")
    return dataclasses.replace(spec_from_dict(data, path.parent), source=path)


def _count(study: Study) -> int:
    n = len(study.modes) * len(study.robots) * len(study.stabilizers) * len(study.profiles)
    for axis in study.axes:
        if not axis.random:
            n *= len(axis.values)
    return n * max(study.samples, 1)


def walk_id(config: Mapping[str, Any], perturb: Mapping[str, Any]) -> str:
    """The id of the walk ``config`` and ``perturb`` set (16 hex digits).

    The hash is of the full configuration ``config`` resolves to; a configuration that
    is invalid (its walk a row with its error) is hashed as given.
    """
    try:
        resolved: Mapping[str, Any] = config_from_dict(config).to_dict()
    except ConfigError:
        resolved = {"invalid": config}
    text = json.dumps({"config": resolved, "perturb": perturb}, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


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
