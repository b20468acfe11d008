"""The packages form a pipeline: imports run one way, and no two packages import each other.

The graph is read from the source (every ``import``, lazy ones inside functions too, and the
``"aoisearch.x.y"`` strings of the lazy-import tables), one node per top-level folder or module of
``aoisearch``. ``ALLOWED`` is the layering docs/architecture.md describes.
"""

from __future__ import annotations

import ast
import graphlib
import re
from pathlib import Path

import aoisearch

PACKAGE_DIR = Path(aoisearch.__file__).parent
_BASE = {"config", "errors", "types", "fileio", "lazy"}
_WORLD = _BASE | {"scenario", "sim"}

#: package -> the packages it may import (besides itself).
ALLOWED: dict[str, set[str]] = {
    "errors": set(),
    "types": set(),
    "lazy": set(),
    "config": {"errors", "types"},
    "fileio": {"errors"},
    "scenario": _BASE,
    "sim": _WORLD,
    "envs": _WORLD,
    "agents": _WORLD | {"envs"},
    "policies": _WORLD | {"envs", "agents"},
    "experiments": _WORLD | {"envs", "agents", "policies"},
    "training": _WORLD | {"envs", "agents", "policies", "experiments"},
    "field": _WORLD | {"envs", "agents", "policies"},
    "testing": _WORLD | {"envs", "agents", "policies"},
    "cli": _WORLD | {"envs", "agents", "policies", "experiments", "training", "field", "testing"},
    "__init__": {"envs"},
}
_MODULE_STRING = re.compile(r"aoisearch(\.\w+)+(:\w+)?")


def node_of(path: Path) -> str:
    rel = path.relative_to(PACKAGE_DIR).parts
    return rel[0] if len(rel) > 1 else rel[0].removesuffix(".py")


def imported_packages(path: Path) -> set[str]:
    names: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module)
        elif isinstance(node, ast.Constant) and isinstance(node.value, str):
            lazy = _MODULE_STRING.fullmatch(node.value)  # "aoisearch.x.y" or "aoisearch.x:factory"
            names.update([lazy.group(0).split(":")[0]] if lazy else [])
    return {n.split(".")[1] for n in names if n.startswith("aoisearch.")}


def package_graph() -> dict[str, dict[str, list[str]]]:
    """package -> {imported package: [files that import it]}."""
    graph: dict[str, dict[str, list[str]]] = {}
    for path in sorted(PACKAGE_DIR.rglob("*.py")):
        src = node_of(path)
        edges = graph.setdefault(src, {})
        for dst in imported_packages(path) - {src}:
            edges.setdefault(dst, []).append(str(path.relative_to(PACKAGE_DIR)))
    return graph


def test_every_package_has_a_place_in_the_layering() -> None:
    new = sorted(set(package_graph()) - set(ALLOWED))
    assert not new, f"add {', '.join(new)} to ALLOWED here and to docs/architecture.md"


def test_packages_import_only_the_layers_below_them() -> None:
    bad = [
        f"{src} -> {dst} ({', '.join(files)})"
        for src, edges in package_graph().items()
        for dst, files in edges.items()
        if dst not in ALLOWED.get(src, set())
    ]
    assert not bad, "imports against the layering:\n" + "\n".join(bad)


def test_the_package_import_graph_is_acyclic() -> None:
    graph = {src: set(edges) for src, edges in package_graph().items()}
    graphlib.TopologicalSorter(graph).prepare()  # raises CycleError naming the cycle


def test_the_allowed_layering_is_itself_acyclic() -> None:
    graphlib.TopologicalSorter({src: deps - {src} for src, deps in ALLOWED.items()}).prepare()


def test_the_reader_sees_lazy_imports_and_import_tables(tmp_path: Path) -> None:
    source = tmp_path / "m.py"
    source.write_text(
        '"""Mentions aoisearch.cli in prose."""\n'
        "import aoisearch.sim\n"
        "def f():\n"
        "    from aoisearch.policies.learned import weights_dir\n"
        'TABLE = {"x": "aoisearch.training.driver:run_training", "y": "aoisearch.field"}\n'
    )
    assert imported_packages(source) == {"sim", "policies", "training", "field"}
