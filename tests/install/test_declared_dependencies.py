"""Every import of every distribution is one of its declared dependencies.

Read from the sources (ast), not by importing: an import at module level must be a
dependency proper (or of the extra its subpackage belongs to); an import inside a function
may come from any of the distribution's extras; one under `try: ... except ImportError` copes
with its absence and is not checked. The role venvs (test_role_installs.py) then check the same
thing by installing and importing."""

from __future__ import annotations

import ast
import functools
import importlib.metadata
import re
import sys
import tomllib
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

# Subpackages that only an extra's users import, and that extra.
EXTRA_SUBPACKAGES = {"armhand.client.monitor": "monitor", "armhand.client.recordings": "monitor"}
# Import names of packages the workspace need not have installed (the peers extra).
KNOWN_NAMES = {"eaik": "eaik", "roboticstoolbox": "roboticstoolbox-python", "spatialmath": "spatialmath-python"}


def _norm(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower()


def _requirement_name(requirement: str) -> str:
    return _norm(re.match(r"[A-Za-z0-9._-]+", requirement.strip()).group(0))


@dataclass
class Distribution:
    name: str
    module: str
    src: Path
    base: set[str]
    extras: dict[str, set[str]]


def _distributions() -> list[Distribution]:
    found = []
    for pyproject in sorted(ROOT.glob("**/pyproject.toml")):
        if ".venv" in pyproject.parts or pyproject.parent == ROOT:
            continue
        data = tomllib.loads(pyproject.read_text())
        project = data["project"]
        module = data["tool"]["uv"]["build-backend"]["module-name"]
        extras = {k: {_requirement_name(r) for r in v} for k, v in project.get("optional-dependencies", {}).items()}
        found.append(Distribution(_norm(project["name"]), module, pyproject.parent / "src" / Path(*module.split(".")),
                                  {_requirement_name(r) for r in project.get("dependencies", [])}, extras))
    return found


DISTRIBUTIONS = _distributions()
ARMHAND_MODULES = {d.module: d.name for d in DISTRIBUTIONS}


@functools.cache
def _installed_names() -> dict[str, list[str]]:
    return importlib.metadata.packages_distributions()


def _distribution_of(module: str) -> str | None:
    """The distribution an absolute import name comes from; None for the standard library."""
    top = module.split(".")[0]
    if top in sys.stdlib_module_names:
        return None
    if top == "armhand":
        owner = ".".join(module.split(".")[:2])
        return ARMHAND_MODULES.get(owner, f"<unknown armhand package {owner}>")
    if top in KNOWN_NAMES:
        return KNOWN_NAMES[top]
    names = _installed_names().get(top)
    return _norm(names[0]) if names else f"<not installed: {top}>"


def _catches_import_error(handler: ast.ExceptHandler) -> bool:
    kinds = handler.type.elts if isinstance(handler.type, ast.Tuple) else [handler.type]
    return handler.type is None or any(getattr(k, "id", None) in ("ImportError", "ModuleNotFoundError", "Exception")
                                       for k in kinds)


def _imports(tree: ast.AST):
    """(module, line, deferred) for every absolute import; deferred = inside a function.
    Imports under `except ImportError` and `if TYPE_CHECKING:` blocks are skipped."""

    def walk(node: ast.AST, conditional: bool):
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.If) and "TYPE_CHECKING" in ast.unparse(child.test):
                continue
            inner = conditional or isinstance(child, ast.FunctionDef | ast.AsyncFunctionDef | ast.Lambda)
            if isinstance(child, ast.Try) and any(_catches_import_error(h) for h in child.handlers):
                for part in (*child.handlers, *child.orelse, *child.finalbody):
                    yield from walk_one(part, conditional)
                continue
            yield from walk_one(child, inner)

    def walk_one(node: ast.AST, conditional: bool):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield alias.name, node.lineno, conditional
        elif isinstance(node, ast.ImportFrom) and not node.level and node.module:
            yield node.module, node.lineno, conditional
        yield from walk(node, conditional)

    yield from walk(tree, False)


@pytest.mark.parametrize("distribution", DISTRIBUTIONS, ids=lambda d: d.name)
def test_every_import_is_a_declared_dependency(distribution: Distribution):
    assert distribution.src.is_dir(), distribution.src
    all_extras = set().union(*distribution.extras.values()) if distribution.extras else set()
    undeclared = []
    for path in sorted(distribution.src.rglob("*.py")):
        module = ".".join(path.relative_to(distribution.src.parents[len(distribution.module.split(".")) - 1])
                          .with_suffix("").parts)
        extra = next((e for prefix, e in EXTRA_SUBPACKAGES.items() if module.startswith(prefix)), None)
        required = distribution.base | distribution.extras.get(extra, set())
        for name, line, conditional in _imports(ast.parse(path.read_text(), str(path))):
            source = _distribution_of(name)
            if source is None or source == distribution.name:
                continue
            allowed = required | all_extras if conditional else required
            if source not in allowed:
                where = "in a function" if conditional else "at module level"
                undeclared.append(f"{path.relative_to(ROOT)}:{line}: {name} ({source}, {where})")
    assert not undeclared, f"{distribution.name} imports what it does not declare:\n" + "\n".join(undeclared)


def test_the_check_sees_module_level_and_deferred_imports_and_skips_guarded_ones():
    tree = ast.parse("import numpy\ntry:\n    import eaik\nexcept ImportError:\n    pass\n"
                     "def f():\n    import rerun\n")
    assert sorted(_imports(tree)) == [("numpy", 1, False), ("rerun", 7, True)]
