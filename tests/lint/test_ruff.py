"""ruff finds nothing in the sources, with the rules of the root pyproject's [tool.ruff]."""

from __future__ import annotations

import subprocess

from tests.lint.tools import ROOT, tool


def test_ruff_finds_nothing():
    # --no-cache: a CI clone stays as it was checked out.
    result = subprocess.run(
        [tool("ruff"), "check", "--no-cache", "--output-format", "concise", "."],
        cwd=ROOT, capture_output=True, text=True, timeout=300,
    )
    assert result.returncode == 0, f"ruff check found problems:\n{result.stdout}\n{result.stderr}"
