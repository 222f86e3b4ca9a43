"""The hand server meeting every fault the SSC-32 simulator can raise: each
is seen in the state within 1.5 s and says what happened, the move pending when it struck
gets exactly one reply, and the server recovers by itself once the fault clears."""

from __future__ import annotations

import asyncio

import pytest

from tests.faults.fault_probe import LineFault, StateWatch, cycle_faults
from tests.fixtures.hand_cell import hand_cell

LINE_FAULTS = {
    "mute": LineFault(None, "did not answer", {"timeout", "not_ready"}),
    "garbage": LineFault(None, "unreadable", {"device_error", "not_ready"}),
    "truncate": LineFault(None, "did not answer", {"timeout", "not_ready"}),
    # 115200 baud carries a 9-byte answer in 0.8 ms: only a device far slower than its
    # line stands out from scheduling noise (see armhand.runtime.line_health).
    "slow": LineFault(100.0, "answers slowly", {"ok"}),
    "drop": LineFault(None, "", {"not_ready", "timeout"}),
}


@pytest.mark.timeout(180)
async def test_every_line_fault_is_detected_answered_and_recovered(tmp_path, zenoh_endpoint):
    async with hand_cell(tmp_path, zenoh_endpoint) as cell:
        watch = StateWatch(asyncio.get_running_loop())
        cell.client.hand.subscribe(watch)

        async def works_again():
            await cell.client.hand.move_pulses({7: 1600}, ms=0)
            assert cell.sim.targets().get(7) == 1600, "the move after recovery did not arrive"

        await cycle_faults(cell.sim, watch, cell.client.node, cell.client.node.keys.hand_cmd, LINE_FAULTS,
                           lambda i: {"op": "move_pulses", "pw": {"7": 1400 + 20 * i}, "ms": 0}, works_again)
