"""The arm server meeting every fault the CR1 simulator can raise: each
is seen in the state within 1.5 s and says what happened, the request pending when it
struck gets exactly one reply (timeout, not_ready or device_error), and the server
recovers by itself once the fault clears. One cell for all faults, in turn."""

from __future__ import annotations

import asyncio

import pytest

from armhand.schemas import encode
from armhand.tools.load.counted_request import counted_request
from tests.faults.fault_probe import DETECTION_BUDGET_S, LineFault, StateWatch, cycle_faults
from tests.fixtures.arm_cell import arm_cell

LINE_FAULTS = {
    "mute": LineFault(None, "did not answer", {"timeout", "not_ready"}),
    "garbage": LineFault(None, "unreadable", {"device_error", "not_ready"}),
    "truncate": LineFault(None, "did not answer", {"timeout", "not_ready"}),
    # JPOSF's 95 characters at a tenth of 9600 baud outlast its timeout.
    "slow": LineFault(10.0, "", {"timeout", "ok"}),
    "drop": LineFault(None, "", {"not_ready", "timeout"}),
}


@pytest.mark.timeout(180)
async def test_every_line_fault_is_detected_answered_and_recovered(tmp_path, zenoh_endpoint):
    async with arm_cell(tmp_path, zenoh_endpoint) as cell:
        watch = StateWatch(asyncio.get_running_loop())
        cell.arm.subscribe(watch)

        async def works_again():
            assert len(await cell.arm.get_joints()) == 6

        await cycle_faults(cell.sim, watch, cell.client.node, cell.client.node.keys.arm_cmd, LINE_FAULTS,
                           lambda _i: {"op": "get_joints"}, works_again)


@pytest.mark.timeout(120)
async def test_an_alarm_mid_move_stops_it_shows_in_the_state_and_reset_recovers(tmp_path, zenoh_endpoint):
    async with arm_cell(tmp_path, zenoh_endpoint) as cell:
        loop = asyncio.get_running_loop()
        watch = StateWatch(loop)
        cell.arm.subscribe(watch)
        await cell.ready(jovrd=10)
        await cell.arm.mvj([40.0, 30.0, 100.0, 0.0, 45.0, 0.0])  # 40 deg of J1 at 10 %: seconds
        await watch.first(loop.time(), lambda s: s.get("moving"))
        pending = asyncio.create_task(counted_request(cell.client.node.session, cell.client.node.keys.arm_cmd,
                                                      encode({"op": "wait_stop", "timeout_s": 30}), 35.0))
        injected = loop.time()
        await cell.sim.inject("alarm")
        detected = await watch.first(injected, lambda s: s.get("alarm") is not None)
        assert detected <= DETECTION_BUDGET_S, f"alarm seen after {detected:.2f} s"
        assert not cell.sim.snapshot().moving, "the controller stops on an alarm"
        stopped = await watch.first(injected, lambda s: s.get("alarm") is not None and not s.get("moving"))
        assert stopped <= DETECTION_BUDGET_S + 0.5, stopped
        assert watch.latest()["alarm"]["no"] == 1010
        event = await cell.wait_event("alarm")
        assert "1010" in event["message"] and "Collision" in event["message"], event
        answer = await pending
        assert answer.replies == 1, (answer.replies, answer.outcome)
        await cell.arm.reset()
        await watch.first(loop.time(), lambda s: s.get("alarm") is None)
        await cell.arm.mvj([0.0, 30.0, 100.0, 0.0, 45.0, 0.0])
        await cell.arm.wait_stop(timeout_s=30)
        assert abs(cell.sim.snapshot().q[0]) < 0.01
