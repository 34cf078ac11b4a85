"""The folders are the architecture: every import (module level or deferred inside a function) runs downward in
the layer order, and no modules import each other in a circle (issue 20, docs/design.md).

The order, bottom to top: ``seca.errors``; ``files``; ``hardware``; ``derivation``; ``audit``; ``codegen``;
``pipeline``; ``simulation`` (the generated controller on a plant, beside the pipeline); ``identification`` (the
rig and the fit, on the simulation's plant); ``cli`` on top, the only place that composes the others. The folders
and their installed names are read from pyproject.toml; the imports from the sources with :mod:`ast`, so this
test shares no code with seca.
"""

from __future__ import annotations

import ast
import tomllib
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]

#: the layers bottom to top; a module of layer i may import modules of layers <= i only (its own included)
LAYERS = ("seca", "seca.files", "seca.hardware", "seca.derivation", "seca.audit", "seca.codegen", "seca.pipeline",
          "seca.simulation", "seca.identification", "seca.cli")


@dataclass(frozen=True)
class Edge:
    importer: str
    imported: str
    line: int
    deferred: bool

    def __str__(self) -> str:
        where = "inside a function" if self.deferred else "at module level"
        return f"{self.importer}:{self.line} imports {self.imported} ({where})"


def package_folders(repo: Path) -> dict[str, Path]:
    """Installed package name -> its folder, from pyproject.toml's [tool.setuptools.package-dir]."""
    table = tomllib.loads((repo / "pyproject.toml").read_text(encoding="utf-8"))["tool"]["setuptools"]
    return {name: repo / folder for name, folder in table["package-dir"].items()}


def modules(folders: dict[str, Path]) -> dict[str, Path]:
    """Every module's dotted name -> its file, sub-packages included (a package's own name for __init__.py)."""
    found: dict[str, Path] = {}
    for package, folder in folders.items():
        for path in sorted(folder.rglob("*.py")):
            relative = path.relative_to(folder).with_suffix("").parts
            if any(part.startswith(".") or part == "__pycache__" for part in relative):
                continue
            parts = relative[:-1] if relative[-1] == "__init__" else relative
            name = ".".join((package, *parts))
            if name not in found:  # a sub-folder that is itself a listed package is walked once
                found[name] = path
    return found


def _base(module: str, path: Path, node: ast.ImportFrom) -> str:
    if not node.level:
        return node.module or ""
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    for _ in range(node.level - 1):
        package = package.rpartition(".")[0]
    return f"{package}.{node.module}" if node.module else package


def _targets(module: str, path: Path, node: ast.Import | ast.ImportFrom, known: dict[str, Path]) -> list[str]:
    if isinstance(node, ast.Import):
        names = [alias.name for alias in node.names]
    else:
        base = _base(module, path, node)
        names = [f"{base}.{alias.name}" if f"{base}.{alias.name}" in known else base for alias in node.names]
    resolved = []
    for name in names:
        while name and name not in known:
            name = name.rpartition(".")[0]
        if name:
            resolved.append(name)
    return resolved


def edges(known: dict[str, Path]) -> Iterator[Edge]:
    """Every import of one of ``known`` by one of ``known``: at module level and deferred (any depth)."""
    for module, path in known.items():
        tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
        top = {id(node) for node in tree.body}
        top |= {id(inner) for node in tree.body if isinstance(node, ast.If | ast.Try) for inner in ast.walk(node)}
        for node in ast.walk(tree):
            if isinstance(node, ast.Import | ast.ImportFrom):
                for target in _targets(module, path, node, known):
                    if target != module:
                        yield Edge(module, target, node.lineno, id(node) not in top)


def layer(module: str) -> int:
    """The index in :data:`LAYERS` of the longest layer name that is ``module`` or a prefix of it."""
    matches = [i for i, name in enumerate(LAYERS) if module == name or module.startswith(name + ".")]
    return max(matches, key=lambda i: len(LAYERS[i]))


def upward(found: list[Edge]) -> list[Edge]:
    return [edge for edge in found if layer(edge.imported) > layer(edge.importer)]


def circles(found: list[Edge]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan, iterative)."""
    graph: dict[str, set[str]] = {}
    for edge in found:
        graph.setdefault(edge.importer, set()).add(edge.imported)
        graph.setdefault(edge.imported, set())
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    components: list[list[str]] = []
    for root in sorted(graph):
        if root in index:
            continue
        work = [(root, iter(sorted(graph[root])))]
        index[root] = low[root] = len(index)
        stack.append(root)
        on_stack.add(root)
        while work:
            node, children = work[-1]
            child = next(children, None)
            if child is None:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[node])
                if low[node] == index[node]:
                    component = []
                    while True:
                        member = stack.pop()
                        on_stack.discard(member)
                        component.append(member)
                        if member == node:
                            break
                    if len(component) > 1:
                        components.append(sorted(component))
            elif child not in index:
                index[child] = low[child] = len(index)
                stack.append(child)
                on_stack.add(child)
                work.append((child, iter(sorted(graph[child]))))
            elif child in on_stack:
                low[node] = min(low[node], index[child])
    return components


@pytest.fixture(scope="module")
def seca_edges() -> list[Edge]:
    return list(edges(modules(package_folders(REPO))))


def test_every_layer_of_the_order_is_a_package() -> None:
    assert set(LAYERS) == set(package_folders(REPO)) | {"seca"}


def test_no_import_runs_upward(seca_edges: list[Edge]) -> None:
    assert [str(edge) for edge in upward(seca_edges)] == []


def test_no_modules_import_each_other_in_a_circle(seca_edges: list[Edge]) -> None:
    assert circles(seca_edges) == []


def test_the_walk_sees_seca(seca_edges: list[Edge]) -> None:
    """The walk finds the imports it should: the command line imports the pipeline, the pipeline the hardware."""
    pairs = {(layer(e.importer), layer(e.imported)) for e in seca_edges}
    assert (LAYERS.index("seca.pipeline"), LAYERS.index("seca.hardware")) in pairs
    assert len(seca_edges) > 200


def _tree(tmp_path: Path, files: dict[str, str]) -> dict[str, Path]:
    (tmp_path / "pyproject.toml").write_text(
        '[tool.setuptools.package-dir]\n"seca.hardware" = "hardware"\n"seca.audit" = "audit"\n', encoding="utf-8")
    for name, text in files.items():
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / name).write_text(text, encoding="utf-8")
    return modules(package_folders(tmp_path))


def test_a_deferred_upward_import_is_found(tmp_path: Path) -> None:
    """The check can fail: the hardware file importing the audit inside a function is upward."""
    known = _tree(tmp_path, {"hardware/__init__.py": "",
                             "hardware/file.py": "def f():\n    from seca.audit import rules\n",
                             "audit/__init__.py": "", "audit/rules.py": "from seca.hardware.file import f\n"})
    found = list(edges(known))
    assert [str(e) for e in upward(found)] == [
        "seca.hardware.file:2 imports seca.audit.rules (inside a function)"]
    assert circles(found) == [["seca.audit.rules", "seca.hardware.file"]]


def test_a_relative_circle_inside_a_layer_is_found(tmp_path: Path) -> None:
    known = _tree(tmp_path, {"audit/__init__.py": "", "audit/a.py": "from . import b\n",
                             "audit/b.py": "def g():\n    from .a import x\n", "hardware/__init__.py": ""})
    found = list(edges(known))
    assert upward(found) == []
    assert circles(found) == [["seca.audit.a", "seca.audit.b"]]
