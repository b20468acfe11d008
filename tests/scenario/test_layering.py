"""scenario/ stays at the bottom of the pipeline and keeps its optional libraries optional."""

from __future__ import annotations

import ast
from pathlib import Path

import aoisearch.scenario

SCENARIO_DIR = Path(aoisearch.scenario.__file__).parent
FORBIDDEN = (
    "aoisearch.sim",
    "aoisearch.envs",
    "aoisearch.agents",
    "aoisearch.training",
    "gymnasium",
    "torch",
)
OPTIONAL = ("rasterio", "shapely", "pyproj", "matplotlib", "cv2", "tqdm")


def imports(tree: ast.AST, *, top_level_only: bool) -> set[str]:
    nodes = tree.body if top_level_only and isinstance(tree, ast.Module) else ast.walk(tree)
    names: set[str] = set()
    for node in nodes:
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module:
            names.add(node.module)
    return names


def test_no_module_imports_the_layers_above_or_the_rl_stack() -> None:
    for path in sorted(SCENARIO_DIR.glob("*.py")):
        tree = ast.parse(path.read_text())
        for name in imports(tree, top_level_only=False):
            assert not name.startswith(FORBIDDEN), f"{path.name} imports {name}"


def test_optional_libraries_are_imported_lazily() -> None:
    for path in sorted(SCENARIO_DIR.glob("*.py")):
        tree = ast.parse(path.read_text())
        for name in imports(tree, top_level_only=True):
            assert not name.startswith(OPTIONAL), f"{path.name} imports {name} at module level"
