"""The house in order: no import circles, short modules and functions, floors respected.

Read from the source with :mod:`ast` (every import statement, function-level and
``TYPE_CHECKING`` ones included), never by matching text. The floors are STYLE.md's: a
module imports only its own floor and the floors below it.
"""

from __future__ import annotations

import ast
from functools import cache
from pathlib import Path

import pytest

import ezr

SRC = Path(ezr.__file__).resolve().parent
#: Longest module [lines], and the generated ones it does not apply to.
MAX_MODULE_LINES = 400
LONG_MODULES = {"ezr.planning._generated": "generated from the derivation (sympy)"}
#: Longest function or method [lines, decorators excluded], and the declarative tables
#: it does not apply to.
MAX_FUNCTION_LINES = 80
LONG_FUNCTIONS = {
    "ezr.cli.parser.build_parser": "argparse set-up: one declarative table",
    "ezr.planning._generated_cartesian.cartesian_iamr": "generated from the derivation (sympy)",
}

#: STYLE.md's floors, lowest first: a module's floor is that of its longest prefix here.
FLOORS: dict[str, int] = {
    "ezr.errors": 0,
    "ezr.limits": 0,
    "ezr.io": 0,  # atomic writes and npz files, for every floor above
    "ezr._version": 0,
    "ezr.provenance": 0,  # the commit and machine, for every table written
    "ezr.params": 1,
    "ezr.robots.registry": 1,  # the robot catalogue: data only, how figures reach a Config
    "ezr.robots.port_spec": 1,  # what a URDF port states: data only, as the catalogue
    "ezr.config_file": 1,
    "ezr.pattern": 1,  # the planner's result type, read by every floor above
    "ezr.planning": 2,
    "ezr.robots": 3,
    "ezr.consistency": 3,  # the multibody iteration: the planner with the robot's L̇
    "ezr.control": 4,
    "ezr.sim": 5,
    "ezr.report": 6,
    "ezr.walk": 7,
    "ezr.pipeline": 7,  # plan -> check -> simulate for one walk, as ezr.walk
    "ezr.warm": 7,  # a first run's kernels compiled beside its work: plans and walks
    "ezr.workflows": 8,
    "ezr.sweep": 8,
    "ezr.cli": 9,
    "ezr": 9,  # the package's __init__: the public API re-exports every floor
}
#: Imports allowed to climb, (importer, imported): reason.
CLIMBS: dict[tuple[str, str], str] = {}


def _module_name(path: Path) -> str:
    parts = path.relative_to(SRC.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


@cache
def _modules() -> dict[str, Path]:
    """Every module of the package by dotted name (a package by its ``__init__``)."""
    return {_module_name(p): p for p in sorted(SRC.rglob("*.py"))}


@cache
def _tree(name: str) -> ast.Module:
    path = _modules()[name]
    return ast.parse(path.read_text(encoding="utf-8"), filename=str(path))


@cache
def _packages() -> dict[str, bool]:
    """Every module's dotted name: whether it is a package."""
    return {name: path.name == "__init__.py" for name, path in _modules().items()}


def _absolute(importer: str, is_package: bool, node: ast.ImportFrom) -> str:
    """The module an ``ImportFrom`` names, relative imports resolved."""
    if node.level == 0:
        return node.module or ""
    package = importer if is_package else importer.rpartition(".")[0]
    for _ in range(node.level - 1):
        package = package.rpartition(".")[0]
    return f"{package}.{node.module}" if node.module else package


def _edges(tree: ast.Module, name: str, packages: dict[str, bool]) -> list[tuple[str, int]]:
    """The modules of ``packages`` that module ``name`` imports, with the line.

    ``import a.b`` is an edge to ``a.b`` (not to its parent ``a``, imported implicitly);
    ``from a import x`` to ``a`` and, when ``a.x`` is a module, to ``a.x`` too.
    """
    edges = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            edges += [(alias.name, node.lineno) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = _absolute(name, packages.get(name, False), node)
            edges.append((base, node.lineno))
            edges += [(f"{base}.{a.name}", node.lineno) for a in node.names
                      if f"{base}.{a.name}" in packages]  # fmt: skip
    return [(target, line) for target, line in edges if target in packages]


def _imports(name: str) -> list[tuple[str, int]]:
    """The ezr modules ``name`` imports (every statement, nested ones too), with the line."""
    return _edges(_tree(name), name, _packages())


def _graph() -> dict[str, set[str]]:
    return {name: {target for target, _ in _imports(name)} - {name} for name in _modules()}


def _cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One import circle of the graph (its modules, the first repeated last), or None."""
    state: dict[str, int] = {}  # 1: on the current path, 2: done
    path: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        path.append(node)
        for nxt in sorted(graph[node]):
            if state.get(nxt) == 1:
                return [*path[path.index(nxt) :], nxt]
            if nxt not in state and (found := visit(nxt)) is not None:
                return found
        path.pop()
        state[node] = 2
        return None

    for start in sorted(graph):
        if start not in state and (found := visit(start)) is not None:
            return found
    return None


def _floor(name: str) -> int:
    prefixes = [p for p in FLOORS if name == p or name.startswith(p + ".")]
    if not prefixes:
        raise AssertionError(f"{name} has no floor: add it to FLOORS")
    return FLOORS[max(prefixes, key=len)]


def _functions(name: str) -> list[tuple[str, int]]:
    """Every function and method of a module by qualified name, with its length [lines]."""
    out = []

    def walk(node: ast.AST, prefix: str) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.FunctionDef | ast.AsyncFunctionDef):
                qualified = f"{prefix}.{child.name}"
                out.append((qualified, (child.end_lineno or child.lineno) - child.lineno + 1))
                walk(child, qualified)
            elif isinstance(child, ast.ClassDef):
                walk(child, f"{prefix}.{child.name}")
            else:
                walk(child, prefix)

    walk(_tree(name), name)
    return out


def test_the_cycle_finder_reports_a_circle() -> None:
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}
    assert _cycle(graph) == ["a", "b", "c", "a"]
    assert _cycle({"a": {"b"}, "b": set()}) is None


def test_imports_resolve_package_inits_and_submodules() -> None:
    packages = {"p": True, "p.a": False, "p.b": False, "p.sub": True, "p.sub.c": False}
    source = """
import p.sub.c
from p import a, VERSION
from p.sub import helper
from . import b
from .sub import c as renamed
def later():
    from p.b import thing
if TYPE_CHECKING:
    import p.b
    import numpy
"""
    edges = {target for target, _ in _edges(ast.parse(source), "p.a", packages)}
    # `from p import a` is an edge to p/__init__.py and to p.a; `import p.sub.c` to
    # p.sub.c alone (its parents' implicit imports are not counted); function-level and
    # relative and TYPE_CHECKING imports count; numpy is not a module of the package.
    assert edges == {"p.sub.c", "p", "p.a", "p.sub", "p.b"}
    assert [line for target, line in _edges(ast.parse(source), "p.a", packages)
            if target == "p.b"] == [5, 8, 10]  # fmt: skip


def test_no_import_circles() -> None:
    cycle = _cycle(_graph())
    assert cycle is None, "import circle: " + " -> ".join(cycle or [])


def test_no_module_is_too_long() -> None:
    long = {
        name: n
        for name, path in _modules().items()
        if (n := len(path.read_text(encoding="utf-8").splitlines())) > MAX_MODULE_LINES
        and name not in LONG_MODULES
    }
    assert not long, f"modules over {MAX_MODULE_LINES} lines: {long}"


def test_no_function_is_too_long() -> None:
    long = {
        qualified: n
        for name in _modules()
        for qualified, n in _functions(name)
        if n > MAX_FUNCTION_LINES and qualified not in LONG_FUNCTIONS
    }
    assert not long, f"functions over {MAX_FUNCTION_LINES} lines: {long}"


@pytest.mark.parametrize("allowed", sorted(LONG_FUNCTIONS))
def test_the_long_function_allow_list_names_real_functions(allowed: str) -> None:
    module = allowed.rpartition(".")[0]
    assert allowed in {q for q, _ in _functions(module)}


def test_no_lower_floor_imports_a_higher_one() -> None:
    climbs = [
        f"{name}:{line} imports {target} (floor {_floor(name)} -> {_floor(target)})"
        for name in _modules()
        for target, line in _imports(name)
        if _floor(target) > _floor(name) and (name, target) not in CLIMBS
    ]
    assert not climbs, "imports that climb a floor:\n" + "\n".join(climbs)
