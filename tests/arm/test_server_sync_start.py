"""Synchronised starts: a move with `start_at` reaches the controller at that moment."""

from __future__ import annotations

import asyncio
import time

import pytest

from armhand.client import Refused
from armhand.schemas import arm as msg
from tests.fixtures.arm_cell import arm_cell

pytestmark = pytest.mark.skipif("start_at" not in msg.Mvj.__struct_fields__,
                                reason="the wire contract has no start_at on arm moves")


@pytest.mark.timeout(60)
async def test_a_move_with_start_at_arrives_then_and_late_or_far_ones_are_refused(tmp_path, zenoh_endpoint):
    async with arm_cell(tmp_path, zenoh_endpoint) as cell:
        await cell.ready()
        loop = asyncio.get_running_loop()
        start_at = time.time() + 0.6
        await cell.arm.command("mvj", target=[10.0, 30.0, 100.0, 0.0, 45.0, 0.0], start_at=start_at)
        to_loop_clock = loop.time() - time.time()
        arrived = next(r for r in reversed(cell.sim.received) if r.text == "1;1;EXECMOV JAH1")
        assert arrived.complete_at - to_loop_clock >= start_at - 0.005  # never early
        assert arrived.complete_at - to_loop_clock <= start_at + 0.5  # and not lost in the poll traffic
        await cell.arm.wait_stop(timeout_s=5)

        mark = cell.mark()
        with pytest.raises(Refused) as error:
            await cell.arm.command("mvj", target=[0.0, 30.0, 100.0, 0.0, 45.0, 0.0], start_at=time.time() - 1)
        assert error.value.code == "timeout"
        with pytest.raises(Refused) as error:
            await cell.arm.command("mvj", target=[0.0, 30.0, 100.0, 0.0, 45.0, 0.0], start_at=time.time() + 60)
        assert error.value.code == "bad_request"
        await asyncio.sleep(0.2)
        assert cell.command_lines_since(mark) == []
