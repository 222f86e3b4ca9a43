"""The import layers in the root pyproject's [tool.importlinter] hold: a service never imports
the client, tools, the cell or another device; the client no service; schemas nothing."""

from __future__ import annotations

import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def _lint_imports() -> str:
    found = Path(sys.executable).parent / "lint-imports"
    return str(found) if found.exists() else (shutil.which("lint-imports") or "lint-imports")


def test_every_import_layer_contract_is_kept():
    result = subprocess.run([_lint_imports(), "--no-cache"], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, f"lint-imports found broken contracts:\n{result.stdout}\n{result.stderr}"
    assert "0 broken" in result.stdout


def test_the_contracts_cover_every_distribution():
    """A new distribution must be named in the contracts, or nothing checks what it imports."""
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["importlinter"]
    members = [p for p in ROOT.glob("**/pyproject.toml") if ".venv" not in p.parts and p.parent != ROOT]
    modules = {tomllib.loads(p.read_text())["tool"]["uv"]["build-backend"]["module-name"] for p in members}
    assert modules == set(config["root_packages"])
    sources = {m for contract in config["contracts"] for m in contract["source_modules"]}
    assert modules - sources == {"armhand.tools"}  # the developer tools may import anything
