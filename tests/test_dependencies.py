"""Every library the package imports when its modules load is installed by its runtime dependencies.

A library declared only in the test extra would be installed here and missing for a user's
``pip install delineate``; this reads the imports of every module (those at module level, which
fail on import), maps them to distributions with importlib.metadata and checks each is one of
pyproject.toml's runtime dependencies or one they require.
"""

from __future__ import annotations

import ast
import importlib.metadata
import re
import sys
import tomllib
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
#: modules of optional extras, with the extra that installs what they import
EXTRAS = {"core/roads/detector/train": "train", "core/roads/detector/testing.py": "test"}


def module_level_imports(path: Path) -> set[str]:
    """Top-level names of the absolute imports a module runs when it loads (not in functions)."""
    tree = ast.parse(path.read_text(), filename=str(path))
    names: set[str] = set()

    def visit(body: list[ast.stmt]) -> None:
        for node in body:
            if isinstance(node, ast.Import):
                names.update(alias.name.split(".")[0] for alias in node.names)
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names.add(node.module.split(".")[0])
            elif isinstance(node, ast.If) and not _is_type_checking(node.test):
                visit(node.body)
                visit(node.orelse)
            elif isinstance(node, ast.Try):  # an import guarded by except ImportError is optional
                continue

    visit(tree.body)
    return names


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


def _norm(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower()


def requirement_names(specs: list[str]) -> set[str]:
    """The distributions `specs` install: themselves and, through their metadata, what they require."""
    from packaging.requirements import Requirement

    seen: set[str] = set()
    todo = [(Requirement(spec), frozenset()) for spec in specs]
    while todo:
        req, _ = todo.pop()
        name = _norm(req.name)
        if name in seen:
            continue
        seen.add(name)
        try:
            needs = importlib.metadata.requires(req.name) or []
        except importlib.metadata.PackageNotFoundError:
            continue
        for spec in needs:
            sub = Requirement(spec)
            if sub.marker is None or any(sub.marker.evaluate({"extra": e}) for e in (req.extras or {""})):
                todo.append((sub, frozenset()))
    return seen


def test_module_level_imports_are_runtime_dependencies():
    project = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]
    runtime = requirement_names(project["dependencies"])
    distributions = importlib.metadata.packages_distributions()
    missing = []
    for folder in ("core", "app", "schemas"):
        for path in sorted((REPO / folder).rglob("*.py")):
            rel = path.relative_to(REPO).as_posix()
            extra = next((e for prefix, e in EXTRAS.items() if rel.startswith(prefix)), None)
            optional = requirement_names(project["optional-dependencies"][extra]) if extra else set()
            allowed = runtime | optional
            for name in module_level_imports(path):
                if name in sys.stdlib_module_names or name in ("delineate", "__future__"):
                    continue
                dists = {_norm(d) for d in distributions.get(name, [name])}
                if not dists & allowed:
                    missing.append(f"{rel}: {name} ({', '.join(sorted(dists))})")
    assert not missing, "imported but not a runtime dependency:\n" + "\n".join(missing)


def test_the_check_sees_a_missing_dependency(tmp_path):
    module = tmp_path / "m.py"
    module.write_text("import json\nimport skimage.filters\nfrom typing import TYPE_CHECKING\n"
                      "if TYPE_CHECKING:\n    import torch\n"
                      "try:\n    import laspy\nexcept ImportError:\n    laspy = None\n"
                      "def f():\n    import onnx\n")
    assert module_level_imports(module) == {"json", "skimage", "typing"}
