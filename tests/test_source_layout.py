"""The source layout: no import circles, no private names across packages, short modules.

The checks parse every ``src/evogait/**/*.py`` with ``ast`` (nothing is imported):

* every ``import`` and ``from ... import`` counts, at module level and inside
  functions alike; relative imports are resolved; ``from pkg import name`` is an import
  of the submodule ``pkg.name`` when there is one, else of ``pkg/__init__.py``;
  ``import a.b.c`` is an import of ``a/b/c``;
* an import under ``if TYPE_CHECKING:`` (never run: it names a type for annotations) is
  no edge of the cycle graph, so two classes may name each other's types; it still
  counts for the private-name check;
* a package's ``__init__`` importing its own submodules is an import like any other;
* a ``_private`` name (not a ``__dunder__``) may be imported, or read off an imported
  module (``module._name``), only from a module of the same package;
* no source module is longer than ``MAX_LINES`` lines.

Each failure lists every offender, so the message is a to-do list.
"""

from __future__ import annotations

import ast
from dataclasses import dataclass
from functools import cache
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src"
ROOT_PACKAGE = "evogait"
MAX_LINES = 600
"""Longest source module; generated files, data and C templates are not ``.py`` files."""


@dataclass(frozen=True)
class Module:
    """One source file: its dotted name, its path, and whether it is a package."""

    name: str
    path: Path
    is_package: bool

    @property
    def package(self) -> str:
        """The package the module belongs to (a package's ``__init__``: itself)."""
        return self.name if self.is_package else self.name.rpartition(".")[0]

    @property
    def shown(self) -> str:
        """The file's path relative to src/, for messages."""
        return self.path.relative_to(SRC).as_posix()


@dataclass(frozen=True)
class Edge:
    """One import: ``source`` imports ``target``, at ``line``, taking ``names``."""

    source: str
    target: str
    line: int
    names: tuple[str, ...]


@cache
def modules() -> dict[str, Module]:
    """Every source module of the package by dotted name."""
    found: dict[str, Module] = {}
    for path in sorted((SRC / ROOT_PACKAGE).rglob("*.py")):
        parts = list(path.relative_to(SRC).with_suffix("").parts)
        is_package = parts[-1] == "__init__"
        if is_package:
            parts = parts[:-1]
        name = ".".join(parts)
        found[name] = Module(name, path, is_package)
    return found


@cache
def tree(name: str) -> ast.Module:
    """The parsed source of a module."""
    module = modules()[name]
    return ast.parse(module.path.read_text(encoding="utf-8"), filename=str(module.path))


def _absolute(module: Module, node: ast.ImportFrom) -> str:
    """The absolute dotted module a ``from ... import`` names (relative ones resolved)."""
    if not node.level:
        return node.module or ""
    base = module.package.split(".")
    if node.level > 1:
        base = base[: -(node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def _deepest(dotted: str) -> str | None:
    """The longest prefix of ``dotted`` that is a source module, or None."""
    parts = dotted.split(".")
    for end in range(len(parts), 0, -1):
        candidate = ".".join(parts[:end])
        if candidate in modules():
            return candidate
    return None


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
    )


@cache
def type_only(name: str) -> frozenset[int]:
    """ids of the import nodes of a module under ``if TYPE_CHECKING:``."""
    found: set[int] = set()
    for node in ast.walk(tree(name)):
        if isinstance(node, ast.If) and _is_type_checking(node.test):
            for statement in node.body:
                found.update(
                    id(n) for n in ast.walk(statement) if isinstance(n, ast.Import | ast.ImportFrom)
                )
    return frozenset(found)


@cache
def edges(type_checking: bool = False) -> tuple[Edge, ...]:
    """Every import between two source modules, in file and line order.

    Args:
      type_checking: also the imports under ``if TYPE_CHECKING:``.

    Returns:
      The imports, sorted by file, line and target.
    """
    found: list[Edge] = []
    for name, module in modules().items():
        skipped = frozenset() if type_checking else type_only(name)
        for node in ast.walk(tree(name)):
            if id(node) in skipped:
                continue
            if isinstance(node, ast.Import):
                for alias in node.names:
                    target = _deepest(alias.name)
                    if target is not None and target != name:
                        found.append(Edge(name, target, node.lineno, ()))
            elif isinstance(node, ast.ImportFrom):
                origin = _absolute(module, node)
                if origin not in modules():
                    continue
                for alias in node.names:
                    submodule = f"{origin}.{alias.name}"
                    if submodule in modules():
                        target, names = submodule, ()
                    else:
                        target, names = origin, (alias.name,)
                    if target != name:
                        found.append(Edge(name, target, node.lineno, names))
    return tuple(sorted(found, key=lambda e: (e.source, e.line, e.target)))


def _is_private(name: str) -> bool:
    return name.startswith("_") and not (name.startswith("__") and name.endswith("__"))


def _module_aliases(name: str) -> dict[str, str]:
    """Local names bound to whole source modules in a file: {local name: module}."""
    module = modules()[name]
    aliases: dict[str, str] = {}
    for node in ast.walk(tree(name)):
        if isinstance(node, ast.Import):
            for alias in node.names:
                if alias.asname and alias.name in modules():
                    aliases[alias.asname] = alias.name
        elif isinstance(node, ast.ImportFrom):
            origin = _absolute(module, node)
            for alias in node.names:
                submodule = f"{origin}.{alias.name}"
                if submodule in modules():
                    aliases[alias.asname or alias.name] = submodule
    return aliases


def private_uses() -> list[str]:
    """Each import (or module attribute read) of a private name across packages."""
    found: list[str] = []
    for edge in edges(type_checking=True):
        source, target = modules()[edge.source], modules()[edge.target]
        if source.package == target.package:
            continue
        private = [n for n in edge.names if _is_private(n)]
        if _is_private(target.name.rpartition(".")[2]):
            private.append(f"module {target.name}")
        if private:
            found.append(
                f"{source.shown}:{edge.line} imports {', '.join(private)} from {target.name}"
            )
    for name, source in modules().items():
        aliases = _module_aliases(name)
        for node in ast.walk(tree(name)):
            if not (
                isinstance(node, ast.Attribute)
                and isinstance(node.value, ast.Name)
                and node.value.id in aliases
                and _is_private(node.attr)
            ):
                continue
            target = modules()[aliases[node.value.id]]
            if target.package != source.package:
                found.append(
                    f"{source.shown}:{node.lineno} reads {node.value.id}.{node.attr} "
                    f"from {target.name}"
                )
    return found


def cycles() -> list[list[str]]:
    """The strongly connected groups of two or more modules (Tarjan), each sorted."""
    graph: dict[str, set[str]] = {name: set() for name in modules()}
    for edge in edges():
        graph[edge.source].add(edge.target)
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    groups: list[list[str]] = []

    def visit(start: str) -> None:
        # Iterative Tarjan: (node, iterator over its successors).
        work = [(start, iter(sorted(graph[start])))]
        index[start] = low[start] = len(index)
        stack.append(start)
        on_stack.add(start)
        while work:
            node, successors = work[-1]
            for successor in successors:
                if successor not in index:
                    index[successor] = low[successor] = len(index)
                    stack.append(successor)
                    on_stack.add(successor)
                    work.append((successor, iter(sorted(graph[successor]))))
                    break
                if successor in on_stack:
                    low[node] = min(low[node], index[successor])
            else:
                work.pop()
                if work:
                    parent = work[-1][0]
                    low[parent] = min(low[parent], low[node])
                if low[node] == index[node]:
                    group = []
                    while True:
                        member = stack.pop()
                        on_stack.discard(member)
                        group.append(member)
                        if member == node:
                            break
                    if len(group) > 1:
                        groups.append(sorted(group))

    for name in sorted(graph):
        if name not in index:
            visit(name)
    return sorted(groups)


def _describe(group: list[str]) -> str:
    members = set(group)
    lines = [", ".join(modules()[name].shown for name in group)]
    for edge in edges():
        if edge.source in members and edge.target in members:
            what = f" ({', '.join(edge.names)})" if edge.names else ""
            lines.append(
                f"    {modules()[edge.source].shown}:{edge.line} -> "
                f"{modules()[edge.target].shown}{what}"
            )
    return "\n".join(lines)


def test_the_graph_sees_every_kind_of_import() -> None:
    """The parser finds module-level, function-level and package imports."""
    found = {(e.source, e.target) for e in edges()}
    assert len(modules()) > 100
    assert ("evogait.gait", "evogait.gait.matrix") in found  # __init__ on its submodule
    assert ("evogait.gait.matrix", "evogait.gait.base") in found
    assert any(target == "evogait.robot" for _, target in found)  # a package's __init__


def test_no_import_cycles() -> None:
    """No two source files import each other, directly or through others."""
    groups = cycles()
    assert not groups, f"{len(groups)} import cycle(s), each group's files and imports:\n" + (
        "\n".join(_describe(group) for group in groups)
    )


def test_no_private_names_across_packages() -> None:
    """A ``_private`` name is imported only within its own package."""
    found = private_uses()
    assert not found, f"{len(found)} private name(s) taken from another package:\n" + (
        "\n".join(found)
    )


def test_no_long_modules() -> None:
    """No source module is longer than MAX_LINES lines."""
    long = [
        f"{module.shown}: {lines} lines"
        for module in modules().values()
        if (lines := len(module.path.read_text(encoding="utf-8").splitlines())) > MAX_LINES
    ]
    assert not long, f"{len(long)} module(s) over {MAX_LINES} lines:\n" + "\n".join(sorted(long))


def test_the_command_line_imports_no_mujoco_before_it_picks_a_gl_backend():
    """MuJoCo reads ``MUJOCO_GL`` when it is imported, so ``evogait video`` and ``report``
    can pick EGL or OSMesa on a machine without a display only if importing the CLI (and
    the packages every command loads) leaves MuJoCo unimported."""
    import subprocess
    import sys

    code = (
        "import sys, evogait.cli, evogait.robot, evogait.gait, evogait.evolve.config\n"
        "print('mujoco' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False", out.stderr
