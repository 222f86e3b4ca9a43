"""Shared test setup: the run's directory of role venvs, the markers that choose an xdist
worker or start a test early, and a free loopback Zenoh endpoint."""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
import uuid

import pytest

from tests.fixtures.zenoh_helpers import free_port

ROLE_VENVS_ENV = "ARMHAND_ROLE_VENVS"
ROLE_TAG_FILE_ENV = "ARMHAND_ROLE_TAG_FILE"  # tests/install/roles.py: one venv tag for the run

# Marker -> xdist group (`--dist loadgroup` runs one group on one worker, in turn). `cell`:
# tests that start a whole cell (router, simulators, every service as a process) and time what
# it does; the other worker takes everything else, so two cells never compete for the cores.
# `install`: tests that build or run the role venvs, on the worker that builds them.
XDIST_GROUPS = {"cell": "cell", "install": "install"}
# Marker `long`: a test that takes tens of seconds on its own (real device timing, mostly
# waiting). xdist hands out the groups first (largest first), then single tests in collection
# order; a long test collected near the end would leave one worker running it alone while the
# other has nothing left. Such tests are moved to the front of the collection instead; mark
# only tests that share no module- or package-scoped fixture with their neighbours (moved
# away from them, such a fixture would be set up twice).
LONG_MARKER = "long"


def pytest_configure(config):
    """The `long` marker; one directory of role venvs (tests/install/roles.py) and one file
    for their tag for the whole run: named here, in the controlling process, so every xdist
    worker (started after this) shares them."""
    config.addinivalue_line("markers", f"{LONG_MARKER}: takes tens of seconds alone; started early in a run")
    if not hasattr(config, "workerinput"):
        _compile_kernels_once()
    if not hasattr(config, "workerinput") and ROLE_VENVS_ENV not in os.environ:
        os.environ[ROLE_VENVS_ENV] = os.path.join(tempfile.gettempdir(), f"armhand-roles-{uuid.uuid4().hex[:12]}")
        config._armhand_role_venvs = os.environ[ROLE_VENVS_ENV]
    if not hasattr(config, "workerinput") and ROLE_TAG_FILE_ENV not in os.environ:
        os.environ[ROLE_TAG_FILE_ENV] = os.path.join(tempfile.gettempdir(), f"armhand-role-tag-{uuid.uuid4().hex[:12]}")
        config._armhand_role_tag_file = os.environ[ROLE_TAG_FILE_ENV]


def _compile_kernels_once() -> None:
    """Every kinematics kernel into numba's cache, in the controlling process before the
    workers start. On a fresh clone the first processes of the run otherwise compile them
    (about 29 CPU s) while the other worker's tests time real device behaviour next to them;
    with a warm cache this only loads them (about 1.5 s)."""
    from armhand.kinematics import warmup

    warmup()


def pytest_unconfigure(config):
    made = getattr(config, "_armhand_role_venvs", None)
    if made:
        shutil.rmtree(made, ignore_errors=True)
        os.environ.pop(ROLE_VENVS_ENV, None)
    tag_file = getattr(config, "_armhand_role_tag_file", None)
    if tag_file:
        for path in (tag_file, tag_file + ".lock"):
            with contextlib.suppress(FileNotFoundError):
                os.remove(path)
        os.environ.pop(ROLE_TAG_FILE_ENV, None)


def pytest_collection_modifyitems(config, items):
    for item in items:
        for marker, group in XDIST_GROUPS.items():
            if item.get_closest_marker(marker) is not None:
                item.add_marker(pytest.mark.xdist_group(group))
    # A stable sort: the long tests first, everything else in its collected order (the same
    # on every worker, as xdist requires).
    items.sort(key=lambda item: item.get_closest_marker(LONG_MARKER) is None)


@pytest.fixture
def zenoh_endpoint() -> str:
    """A fresh loopback TCP endpoint for one test's Zenoh sessions."""
    return f"tcp/127.0.0.1:{free_port()}"
