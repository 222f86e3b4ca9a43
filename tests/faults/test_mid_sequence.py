"""A line fault on one device while a synchronised sequence runs: the
coordinator aborts with the reason and the other device is stopped; once the fault
clears the cell runs again. One cell (the folder's, tests/faults/conftest.py), the faults
in turn."""

from __future__ import annotations

import asyncio

import pytest

from tests.faults.fault_probe import DETECTION_BUDGET_S
from tests.fixtures import whole_cell as steps
from tests.fixtures.whole_cell import SimulatedCellHarness

# The folder's shared cell runs on the package's event loop (tests/faults/conftest.py).
pytestmark = [pytest.mark.cell, pytest.mark.asyncio(loop_scope="package")]

# (device whose line fails, fault, value, the other device that must stop)
CASES = [("hand", "mute", None, "arm"), ("arm", "garbage", None, "hand"), ("arm", "alarm", None, "hand")]
# Detection, the coordinator's stop, and the CR1's deceleration.
STOP_BUDGET_S = DETECTION_BUDGET_S + 1.0


@pytest.mark.timeout(150)
async def test_a_fault_on_one_device_stops_the_other_and_the_cell_recovers(faults_cell):
    cell = faults_cell
    await steps.ready(cell, jovrd=15)
    for device, fault, value, other in CASES:
        sim = cell.cr1 if device == "arm" else cell.ssc32
        accepted = await cell.client.coord.run(sequence=steps.slow_sequence(f"{fault} on the {device}"))
        await steps.wait_moving(cell)
        await sim.inject(fault, value)
        took = await steps.wait_still(cell, other, timeout=10)
        assert took <= STOP_BUDGET_S, f"{fault} on the {device}: the {other} stopped after {took:.2f} s"
        final = await cell.client.coord.follow(accepted["sequence"], timeout=15)
        assert final["state"] == "aborted" and device in final["reason"], final
        await sim.clear(fault)
        if fault == "alarm":
            await cell.client.arm.reset()
        await wait_healthy(cell)
        await cell.client.arm.wait_stop(timeout_s=30)
    again = await cell.client.coord.run(sequence=steps.slow_sequence("after the faults", steps=2))
    final = await cell.client.coord.follow(again["sequence"], timeout=30)
    assert final["state"] == "done", final


async def wait_healthy(cell: SimulatedCellHarness) -> None:
    async with asyncio.timeout(15):
        while True:
            arm, hand = await cell.client.arm.state(), await cell.client.hand.state()
            if all(s.get("connected") and s.get("fault") is None for s in (arm, hand)) and arm.get("alarm") is None:
                return
            await asyncio.sleep(0.1)
