"""Shared test helpers: free loopback ports and Zenoh configs that stay on 127.0.0.1."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from zenoh_helpers import free_port  # noqa: E402

# Suites that start a whole cell (router, simulators, every service as a process) and time
# what it does: one worker runs them in turn, the other worker takes everything else.
CELL_SUITES = ("coordinator", "deploy_netns", "faults", "load")


def pytest_collection_modifyitems(config, items):
    for item in items:
        parts = Path(str(item.fspath)).resolve().relative_to(ROOT / "tests").parts
        if parts and parts[0] in CELL_SUITES:
            item.add_marker(pytest.mark.xdist_group("cell"))


@pytest.fixture
def zenoh_endpoint() -> str:
    """A fresh loopback TCP endpoint for one test's Zenoh sessions."""
    return f"tcp/127.0.0.1:{free_port()}"
