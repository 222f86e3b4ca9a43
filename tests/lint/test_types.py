"""mypy finds no type errors in the contract (armhand.schemas), the runtime every service is
built on and the typed client API, with the settings of the root pyproject's [tool.mypy]."""

from __future__ import annotations

import subprocess

from tests.lint.tools import ROOT, tool


def test_mypy_finds_no_type_errors(tmp_path):
    # The cache in tmp_path: every run checks from scratch and the clone stays as checked out.
    result = subprocess.run(
        [tool("mypy"), "--cache-dir", str(tmp_path / "mypy-cache")],
        cwd=ROOT, capture_output=True, text=True, timeout=600,
    )
    assert result.returncode == 0, f"mypy found type errors:\n{result.stdout}\n{result.stderr}"
    assert "Success: no issues found" in result.stdout
