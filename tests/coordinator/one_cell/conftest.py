"""One whole cell for the folder's coordinator suites (synchronised steps, picks, the motion
lease, overlapped sequences): starting one costs seconds of CPU for every service process, and
these suites only drive it. Each test readies what it needs from wherever an earlier one left
the cell (`ready_from_anywhere`) and leaves nothing behind that would refuse the next one: no
lease held, no move running, no tap on a line.

The cell's simulators run on the event loop it was started on, so the folder's tests run on
the package's loop (`pytest.mark.asyncio(loop_scope="package")`); pytest closes it after the
folder's last test, which frees the cores for the rest of the run."""

from __future__ import annotations

from collections.abc import AsyncIterator

import pytest_asyncio

from tests.fixtures.whole_cell import SimulatedCellHarness

PREFIX = "armhand-t-coord"


@pytest_asyncio.fixture(loop_scope="package", scope="package")
async def cell() -> AsyncIterator[SimulatedCellHarness]:
    async with SimulatedCellHarness(prefix=PREFIX) as harness:
        yield harness
