"""kill -9 of each service while the cell moves: the rest detects it
through liveliness and stops safely; restarting the killed service restores the cell
without restarting the others. One cell (the folder's, tests/faults/conftest.py), the arm,
hand and coordinator services killed in turn."""

from __future__ import annotations

import asyncio
import signal

import pytest

from armhand.runtime import NoService, Refused
from tests.fixtures import whole_cell as steps

# The folder's shared cell runs on the package's event loop (tests/faults/conftest.py).
pytestmark = [pytest.mark.cell, pytest.mark.asyncio(loop_scope="package")]

# What must stand still after the victim died: the devices whose server still lives (the
# coordinator's lease token going stops both devices through their servers).
STOPPED_AFTER = {"arm": ("hand",), "hand": ("arm",), "coord": ("arm", "hand")}
# Liveliness loss, the stop request, and the CR1's deceleration (ACCEL 100: 0.2 s).
STOP_BUDGET_S = 2.5


@pytest.mark.timeout(240)
async def test_kill_9_mid_sequence_stops_the_rest_and_a_restart_restores_the_cell(faults_cell):
    cell = faults_cell
    supervisor = cell.supervisor
    for victim, stopped in STOPPED_AFTER.items():
        await steps.ready(cell, jovrd=15)
        accepted = await answering(cell.client.coord.run, sequence=steps.slow_sequence(f"kill {victim}"))
        await steps.wait_moving(cell)
        others = {c.name: c.process.pid for c in supervisor.children if c.name != victim}
        next(c for c in supervisor.children if c.name == victim).process.send_signal(signal.SIGKILL)
        for device in stopped:
            took = await steps.wait_still(cell, device, timeout=10)
            assert took <= STOP_BUDGET_S, f"the {device} stopped {took:.2f} s after the {victim} server died"
        if victim != "coord":
            final = await cell.client.coord.follow(accepted["sequence"], timeout=10)
            assert final["state"] == "aborted" and victim in final["reason"], final

        await supervisor.restart(victim)
        await supervisor.wait_alive([victim], timeout=60)
        assert {c.name: c.process.pid for c in supervisor.children if c.name != victim} == others, \
            f"another service was restarted after the {victim}"
        assert not supervisor.crashed()
        await answering(cell.client.arm.wait_stop, timeout_s=30)  # a CR1 whose server died ends its move
        await answering(cell.client.hand.wait_stop, timeout_s=30)
    await cell.client.arm.jovrd(100)
    again = await answering(cell.client.coord.run, sequence=steps.slow_sequence("after the restarts", steps=2))
    final = await cell.client.coord.follow(again["sequence"], timeout=30)
    assert final["state"] == "done", final


async def answering(call, **fields) -> dict:
    """`call(**fields)` once the restarted service serves it: until then the honest answers
    are NoService (its queryable is not declared yet) or not_ready (its device line, or the
    coordinator's view of the new server, is not up yet)."""
    async with asyncio.timeout(30):
        while True:
            try:
                return await call(**fields)
            except NoService:
                pass
            except Refused as refusal:
                if refusal.code != "not_ready":
                    raise
            await asyncio.sleep(0.2)
