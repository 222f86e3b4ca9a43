from __future__ import annotations

import asyncio

import pytest

from tests.fixtures.zenoh_helpers import free_port
from tests.recordings.sample_run import SampleRun, record_sample_run


@pytest.fixture(scope="package")
def sample_run(tmp_path_factory) -> SampleRun:
    """One recorded run shared by the replay and export tests (they only read it)."""
    directory = tmp_path_factory.mktemp("sample-run")
    return asyncio.run(record_sample_run(directory, f"tcp/127.0.0.1:{free_port()}"))
