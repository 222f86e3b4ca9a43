"""Shared test helpers: free loopback ports and Zenoh configs that stay on 127.0.0.1."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from zenoh_helpers import free_port  # noqa: E402


@pytest.fixture
def zenoh_endpoint() -> str:
    """A fresh loopback TCP endpoint for one test's Zenoh sessions."""
    return f"tcp/127.0.0.1:{free_port()}"
