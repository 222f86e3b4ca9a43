"""The router_process fixture: every router a test starts is stopped at teardown."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.deploy.deploy_helpers import RouterProcess


@pytest.fixture
def router_process():
    """start(config, endpoint) -> RouterProcess; every router started is stopped at teardown."""
    started: list[RouterProcess] = []

    def start(config: Path, endpoint: str) -> RouterProcess:
        router = RouterProcess(config, endpoint)
        started.append(router)
        return router

    yield start
    for router in started:
        router.stop()
