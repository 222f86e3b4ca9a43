"""The device-server skeleton's ordering rule on both devices: the event an op causes
(`accepted`, `refused`, `error`) has reached a subscriber on another Zenoh session by the
time the op's reply reaches the caller."""

from __future__ import annotations

import asyncio
import contextlib
from collections.abc import AsyncIterator
from dataclasses import dataclass
from typing import Any

import pytest

from armhand.client import Refused
from tests.fixtures.arm_cell import READY_Q, arm_cell
from tests.fixtures.hand_cell import hand_cell

pytestmark = pytest.mark.timeout(90)


@dataclass
class Device:
    client: Any  # the client's ArmClient / HandClient
    events: list[dict]

    def of(self, kind: str, op: str, since: int) -> list[dict]:
        return [e for e in self.events[since:] if e["kind"] == kind and e["op"] == op]


@contextlib.asynccontextmanager
async def device(name: str, tmp_path, endpoint: str) -> AsyncIterator[Device]:
    cell_of = arm_cell(tmp_path, endpoint, initial_q=READY_Q) if name == "arm" else hand_cell(tmp_path, endpoint)
    async with cell_of as cell:
        client = getattr(cell.client, name)
        events: list[dict] = []
        client.subscribe(events.append, events=True)
        found = Device(client, events)
        # Until one of the server's events arrives, the subscription may not have reached it.
        async with asyncio.timeout(10):
            while not found.of("accepted", "stop", 0):
                await client.stop()
                await asyncio.sleep(0.05)
        yield found


@pytest.mark.parametrize("name", ["arm", "hand"])
async def test_accepted_and_refused_arrive_before_the_reply(name, tmp_path, zenoh_endpoint):
    async with device(name, tmp_path, zenoh_endpoint) as dev:
        mark = len(dev.events)
        await dev.client.stop()
        assert dev.of("accepted", "stop", mark)

        mark = len(dev.events)
        with pytest.raises(Refused) as error:
            if name == "arm":
                await dev.client.mvj([0, 30, 200, 0, 45, 0])  # J3 beyond its limit: the server refuses
            else:
                await dev.client.move_pulses({3: 1500})  # channel 3 is not wired to the hand
        assert error.value.code == "out_of_range"
        (refused,) = dev.of("refused", "mvj" if name == "arm" else "move_pulses", mark)
        assert refused["data"]["code"] == "out_of_range"


async def test_the_arm_announces_a_move_and_a_controller_refusal_before_answering(tmp_path, zenoh_endpoint):
    async with device("arm", tmp_path, zenoh_endpoint) as dev:
        arm = dev.client
        mark = len(dev.events)
        with pytest.raises(Refused) as error:
            await arm.mvj([10, 30, 100, 0, 45, 0])  # no CNTL: the controller's own refusal
        assert error.value.code == "not_ready"
        (device_error,) = dev.of("error", "mvj", mark)
        assert device_error["data"]["no"] == 6020

        await arm.cntl(True)
        assert dev.of("accepted", "cntl", mark)
        await arm.servo(True)
        mark = len(dev.events)
        await arm.mvj([10, 30, 100, 0, 45, 0])
        (accepted,) = dev.of("accepted", "mvj", mark)
        assert accepted["data"]["final_q"] == pytest.approx([10, 30, 100, 0, 45, 0])
        await arm.wait_stop(timeout_s=10)
