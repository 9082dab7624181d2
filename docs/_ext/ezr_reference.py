"""Pages generated from the code: the configuration reference and the command line.

A page holds a marker line, ``<!-- ezr:configuration -->`` or ``<!-- ezr:cli -->``, which
the ``source-read`` hook replaces with Markdown generated from the parameter dataclasses
(:mod:`ezr.params`, :mod:`ezr.params.loop`: fields, defaults, units from the
``Attributes:`` docstrings, ranges from the classes' ``_RANGES``/``_POSITIVE``/``_CHOICES``
tables) and from the argparse parser of :mod:`ezr.cli`. Nothing is written to disk, so the
pages cannot drift from the code.
"""

from __future__ import annotations

import argparse
import dataclasses
import inspect
import math
import re
import typing
from collections.abc import Iterator
from typing import Any

CONFIG_MARKER = "<!-- ezr:configuration -->"
CLI_MARKER = "<!-- ezr:cli -->"

_UNIT = re.compile(r"\[([^\[\]]+)\]")
_ROLE = re.compile(r":(?:py:)?(\w+):`([^`]+)`")


def sections() -> dict[str, type]:
    """The TOML sections and the parameter class of each, as the config loader has them."""
    from ezr.config_file import _SECTIONS

    return dict(_SECTIONS)


def attribute_docs(cls: type) -> dict[str, str]:
    """Each field's description from the class's Google-style ``Attributes:`` section."""
    doc = inspect.getdoc(cls) or ""
    lines = doc.split("Attributes:", 1)[1].splitlines() if "Attributes:" in doc else []
    docs: dict[str, str] = {}
    name = None
    for line in lines:
        if not line.strip():
            continue
        if not line.startswith(" "):
            break
        match = re.match(r"^    (\w+): (.*)$", line)
        if match:
            name = match.group(1)
            docs[name] = match.group(2).strip()
        elif name is not None:
            docs[name] += " " + line.strip()
    return docs


def unit_of(description: str) -> str:
    """The unit a description states in brackets (``[m]``), or ``""`` for none."""
    outside_code = re.sub(r"``[^`]*``|`[^`]*`", "", description)
    match = _UNIT.search(outside_code)
    return match.group(1) if match else ""


def ranges_of(cls: type) -> dict[str, tuple[float, float]]:
    """The class's table of valid ranges (``_RANGES``)."""
    return dict(getattr(cls, "_RANGES", {}))


def choices_of(cls: type, name: str) -> tuple[Any, ...] | None:
    """The values a field may take, if it takes one of a few."""
    from ezr import params

    if cls is params.RobotParams and name == "name":
        from ezr.robots import robot_names

        return robot_names()
    table: dict[str, tuple[Any, ...]] = getattr(cls, "_CHOICES", {})
    return table.get(name)


def _number(value: float) -> str:
    if isinstance(value, int):
        return str(value)
    return f"{value:g}"


def valid_text(cls: type, name: str) -> str:
    """What is valid for a field, as the reference prints it."""
    choices = choices_of(cls, name)
    if choices is not None:
        return ", ".join(f"`{c}`" for c in choices)
    positive = name in getattr(cls, "_POSITIVE", frozenset())
    bounds = ranges_of(cls).get(name)
    if bounds is None:
        return "> 0" if positive else ""
    low, high = bounds
    if math.isinf(high):
        return f"≥ {_number(low)}"
    opening = "(" if positive else "["
    return f"{opening}{_number(low)}, {_number(high)}]"


def type_text(cls: type, name: str) -> str:
    """The field's type as a TOML user sees it."""
    hint = typing.get_type_hints(cls)[name]
    if typing.get_origin(hint) is typing.Literal:
        return "str"
    if hint is tuple or typing.get_origin(hint) is tuple:
        return "3×3 array"
    return getattr(hint, "__name__", str(hint))


def default_text(value: Any) -> str:
    """A default as it would be written in a TOML file."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return f'"{value}"'
    if isinstance(value, float):
        return f"{value:.6g}"
    if isinstance(value, tuple):
        return "[" + ", ".join(default_text(v) for v in value) + "]"
    return str(value)


def _cell(text: str) -> str:
    text = _ROLE.sub(lambda m: "{" + m.group(1) + "}`" + m.group(2) + "`", text)
    return text.replace("|", "\\|")


def config_rows() -> Iterator[dict[str, str]]:
    """One row per key of every section: section, key, type, default, unit, valid, doc."""
    from ezr.params import Config

    config = Config()
    for section, cls in sections().items():
        docs = attribute_docs(cls)
        defaults = getattr(config, section)
        for f in dataclasses.fields(cls):
            description = docs.get(f.name, "")
            yield {
                "section": section,
                "key": f.name,
                "type": type_text(cls, f.name),
                "default": default_text(getattr(defaults, f.name)),
                "unit": unit_of(description),
                "valid": valid_text(cls, f.name),
                "description": description,
            }


def config_reference() -> str:
    """The configuration reference: a table per TOML section."""
    out: list[str] = []
    rows = list(config_rows())
    for section, cls in sections().items():
        summary = (inspect.getdoc(cls) or "").splitlines()[0]
        where = f"{{class}}`~{cls.__module__}.{cls.__name__}`"
        out += [f"## `[{section}]`", "", f"{_cell(summary)} ({where})", ""]
        out += ["| key | type | default | unit | valid | description |"]
        out += ["|---|---|---|---|---|---|"]
        for row in rows:
            if row["section"] != section:
                continue
            cells = [f"`{row['key']}`", row["type"], f"`{row['default']}`", row["unit"] or "—"]
            cells += [row["valid"] or "—", row["description"]]
            out.append("| " + " | ".join(_cell(c) for c in cells) + " |")
        out.append("")
    return "\n".join(out)


def _option_row(action: argparse.Action) -> list[str]:
    flags = ", ".join(action.option_strings) or action.dest
    if action.metavar and action.option_strings and action.nargs != 0:
        flags += f" {action.metavar}"
    valid = ", ".join(f"`{c}`" for c in action.choices) if action.choices else ""
    default = action.default
    shown = "" if default in (None, False, argparse.SUPPRESS) else default
    if isinstance(shown, list):
        shown = " ".join(map(str, shown))
    required = "required" if action.required else ""
    return [f"`{flags}`", valid or "—", f"`{shown}`" if shown != "" else (required or "—"),
            action.help or ""]  # fmt: skip


def cli_reference() -> str:
    """Every subcommand of ``ezr``: usage, description and options."""
    from ezr.cli import build_parser

    parser = build_parser()
    parser.formatter_class = lambda prog: argparse.HelpFormatter(prog, width=88)
    out = [parser.description or "", "", "```text", parser.format_usage().strip(), "```", ""]
    for action in parser._actions:
        if not isinstance(action, argparse._SubParsersAction):
            continue
        helps = {a.dest: a.help for a in action._choices_actions}
        for name, sub in action.choices.items():
            sub.formatter_class = parser.formatter_class
            out += [f"## `ezr {name}`", "", helps.get(name) or "", ""]
            out += ["```text", sub.format_usage().strip(), "```", "", sub.description or "", ""]
            out += ["| option | choices | default | description |", "|---|---|---|---|"]
            for option in sub._actions:
                if isinstance(option, argparse._HelpAction):
                    continue
                out.append("| " + " | ".join(_cell(c) for c in _option_row(option)) + " |")
            out.append("")
    return "\n".join(out)


def _source_read(app: Any, docname: str, source: list[str]) -> None:
    if CONFIG_MARKER in source[0]:
        source[0] = source[0].replace(CONFIG_MARKER, config_reference())
    if CLI_MARKER in source[0]:
        source[0] = source[0].replace(CLI_MARKER, cli_reference())


_LITERAL = re.compile(r"(``.*?``)")


def _escape_bars(app: Any, what: str, name: str, obj: Any, options: Any, lines: list[str]) -> None:
    """Escape ``|x|`` (an absolute value in plain text) outside literals in docstrings.

    reStructuredText would read it as a substitution reference.
    """
    for i, line in enumerate(lines):
        if "|" not in line or line.lstrip().startswith(("|", "+")):
            continue
        parts = _LITERAL.split(line)
        lines[i] = "".join(p if p.startswith("``") else p.replace("|", "\\|") for p in parts)


def setup(app: Any) -> dict[str, Any]:
    """Register the hooks: generated pages, and docstrings' plain-text bars."""
    app.connect("source-read", _source_read)
    app.connect("autodoc-process-docstring", _escape_bars)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
