"""Shared test helpers: free loopback ports and Zenoh configs that stay on 127.0.0.1."""

from __future__ import annotations

import os
import shutil
import sys
import tempfile
import uuid
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from zenoh_helpers import free_port  # noqa: E402

ROLE_VENVS_ENV = "ARMHAND_ROLE_VENVS"

# Tests that start a whole cell (router, simulators, every service as a process) and time
# what it does: one worker runs them in turn, the other worker takes everything else. The
# rest of those folders (planning, line faults on one server, the fault console) is not a
# cell and goes to either worker, which keeps the two workers' shares close.
CELL_SUITES = ("deploy_netns",)
CELL_TESTS = (
    "coordinator/test_coord_cell.py", "coordinator/test_motion_lease.py", "coordinator/test_demo.py",
    "coordinator/test_up_joins_a_router.py", "faults/test_faults_mid_sequence.py", "faults/test_kill_services.py",
    "load/test_load.py", "identity/test_identity_cell.py",
)


def pytest_configure(config):
    """One directory of role venvs (tests/install/roles.py) for the whole run: named here, in
    the controlling process, so every xdist worker (started after this) shares it."""
    if not hasattr(config, "workerinput") and ROLE_VENVS_ENV not in os.environ:
        os.environ[ROLE_VENVS_ENV] = os.path.join(tempfile.gettempdir(), f"armhand-roles-{uuid.uuid4().hex[:12]}")
        config._armhand_role_venvs = os.environ[ROLE_VENVS_ENV]


def pytest_unconfigure(config):
    made = getattr(config, "_armhand_role_venvs", None)
    if made:
        shutil.rmtree(made, ignore_errors=True)
        os.environ.pop(ROLE_VENVS_ENV, None)


def pytest_collection_modifyitems(config, items):
    for item in items:
        parts = Path(str(item.fspath)).resolve().relative_to(ROOT / "tests").parts
        if parts and (parts[0] in CELL_SUITES or "/".join(parts) in CELL_TESTS):
            item.add_marker(pytest.mark.xdist_group("cell"))


@pytest.fixture
def zenoh_endpoint() -> str:
    """A fresh loopback TCP endpoint for one test's Zenoh sessions."""
    return f"tcp/127.0.0.1:{free_port()}"
