"""One whole cell for the folder's two whole-cell tests (kill -9 of each service, a line fault
mid-sequence): starting one costs about 14 s and 16 s of CPU here, and each test leaves the
cell healthy (services restarted, faults cleared, a final sequence run to its end), as the
other expects to find it.

The cell's simulators run on the event loop it was started on, so the tests that use it run
on the package's loop (`pytest.mark.asyncio(loop_scope="package")`); pytest closes it after
the folder's last test, which frees the cores for the rest of the run."""

from __future__ import annotations

from collections.abc import AsyncIterator

import pytest_asyncio

from tests.fixtures.whole_cell import SimulatedCellHarness

PREFIX = "armhand-t-faults"


@pytest_asyncio.fixture(loop_scope="package", scope="package")
async def faults_cell() -> AsyncIterator[SimulatedCellHarness]:
    async with SimulatedCellHarness(prefix=PREFIX) as cell:
        yield cell
