"""world_dir: a temporary directory every user may enter (pytest's own tmp_path sits under a
root-only /tmp/pytest-of-root, where a service user could not reach its files)."""

from __future__ import annotations

import shutil
import tempfile
from pathlib import Path

import pytest


@pytest.fixture
def world_dir():
    path = Path(tempfile.mkdtemp(prefix="armhand-units-"))
    path.chmod(0o755)
    yield path
    shutil.rmtree(path, ignore_errors=True)
