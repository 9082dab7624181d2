"""The documentation: the generated configuration reference and the strict Sphinx build."""

from __future__ import annotations

import dataclasses
import importlib.util
import math
import re
import subprocess
import sys
from pathlib import Path

import pytest

from ezr.config_file import _SECTIONS
from ezr.params import Config, RobotParams

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"


def _reference_module():
    spec = importlib.util.spec_from_file_location(
        "ezr_reference", DOCS / "_ext" / "ezr_reference.py"
    )
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


ref = _reference_module()


def _sections_of(text: str) -> dict[str, dict[str, list[str]]]:
    """Parse the generated Markdown: section -> key -> its row's cells."""
    out: dict[str, dict[str, list[str]]] = {}
    section = None
    for line in text.splitlines():
        heading = re.match(r"^## `\[(\w+)\]`$", line)
        if heading:
            section = heading.group(1)
            out[section] = {}
            continue
        row = re.match(r"^\| `(\w+)` \| (.*) \|$", line)
        if row and section is not None:
            cells = [c.strip() for c in re.split(r"(?<!\\)\|", row.group(2))]
            out[section][row.group(1)] = cells
    return out


def _expected_range(cls: type, name: str) -> str:
    """What is valid, written independently of the generator, from the class's tables."""
    ranges = getattr(cls, "_RANGES", {})
    positive = name in getattr(cls, "_POSITIVE", frozenset())
    if name in ranges:
        low, high = ranges[name]
        fmt = lambda v: str(v) if isinstance(v, int) else f"{v:g}"  # noqa: E731
        if math.isinf(high):
            return f"≥ {fmt(low)}"
        return ("(" if positive else "[") + f"{fmt(low)}, {fmt(high)}]"
    return "> 0" if positive else "—"


def _expected_unit(cls: type, name: str) -> str:
    doc = cls.__doc__ or ""
    match = re.search(rf"^\s+{name}: (.*?)(?=^\s+\w+: |\Z)", doc, re.S | re.M)
    assert match, f"{cls.__name__}.{name} has no entry in its Attributes: docstring"
    text = re.sub(r"``[^`]*``", "", " ".join(match.group(1).split()))
    unit = re.search(r"\[([^\[\]]+)\]", text)
    return unit.group(1) if unit else "—"


def test_reference_lists_every_key_of_every_section():
    tables = _sections_of(ref.config_reference())
    assert list(tables) == list(_SECTIONS)
    for section, cls in _SECTIONS.items():
        keys = [f.name for f in dataclasses.fields(cls)]
        assert list(tables[section]) == keys, section


def test_reference_units_ranges_and_defaults_are_the_codes():
    tables = _sections_of(ref.config_reference())
    config = Config()
    for section, cls in _SECTIONS.items():
        for f in dataclasses.fields(cls):
            _type, default, unit, valid, description = tables[section][f.name]
            assert unit == _expected_unit(cls, f.name), (section, f.name)
            choices = getattr(cls, "_CHOICES", {}).get(f.name)
            if choices is not None:
                assert valid == ", ".join(f"`{c}`" for c in choices), (section, f.name)
            elif not (cls is RobotParams and f.name == "name"):
                assert valid == _expected_range(cls, f.name), (section, f.name)
            value = getattr(getattr(config, section), f.name)
            if isinstance(value, float):
                assert math.isclose(float(default.strip("`")), value, rel_tol=1e-5)
            assert description, (section, f.name)


def test_every_range_table_names_real_fields():
    for cls in _SECTIONS.values():
        names = {f.name for f in dataclasses.fields(cls)}
        tables = [getattr(cls, t, {}) for t in ("_RANGES", "_POSITIVE", "_CHOICES")]
        for table in tables:
            assert set(table) <= names, (cls.__name__, set(table) - names)


def test_every_numeric_key_has_a_range():
    for cls in _SECTIONS.values():
        for f in dataclasses.fields(cls):
            if cls.__dataclass_fields__[f.name].type in ("float", "int"):
                assert ref.valid_text(cls, f.name), (cls.__name__, f.name)


def test_the_ranges_are_what_the_checks_enforce():
    for section, cls in _SECTIONS.items():
        ranges = getattr(cls, "_RANGES", {})
        for name, (low, high) in ranges.items():
            if math.isinf(high) or section == "simulation":
                continue
            below = low - 1 if isinstance(low, int) else low - max(abs(low), 1.0) * 1e-3
            with pytest.raises(Exception, match=rf"{name}="):
                Config().replace(**{section: {name: below}})


def test_cli_reference_lists_every_subcommand():
    from ezr.cli import build_parser

    text = ref.cli_reference()
    parser = build_parser()
    sub = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
    for name, subparser in sub.choices.items():
        assert f"## `ezr {name}`" in text
        for action in subparser._actions:
            for flag in action.option_strings:
                if flag not in ("-h", "--help"):
                    assert f"`{flag}" in text, (name, flag)


def test_strict_sphinx_build(tmp_path):
    pytest.importorskip("sphinx")
    pytest.importorskip("myst_parser")
    command = [sys.executable, "-m", "sphinx", "-W", "--keep-going", "-q", "-b", "html"]
    result = subprocess.run(
        [*command, str(DOCS), str(tmp_path / "html")],
        capture_output=True,
        text=True,
        cwd=ROOT,
    )
    assert result.returncode == 0, result.stderr[-4000:]
    assert (tmp_path / "html" / "configuration.html").exists()
