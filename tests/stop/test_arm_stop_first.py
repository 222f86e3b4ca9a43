"""The arm server's STOP goes out first: after the exchange on the wire, before the poll that
would follow, before commands queued ahead of it, before a 'wait' move released by the end of
the running one, and before a synchronised start holding the line; a move asked for before
the STOP never goes out after it. Checked on the wire (the order of lines reaching the CR1
simulator), with the exchange in flight held by the test."""

from __future__ import annotations

import asyncio
import time

import pytest

from armhand.client import Refused
from tests.stop.gated_cells import READY_Q, gated_arm

STOP_LINE = "1;1;STOP"
FAR_Q = [60.0, 30.0, 100.0, 0.0, 45.0, 0.0]  # 60 deg of J1: about 4 s at JOVRD 10
OTHER_Q = [5.0, 30.0, 100.0, 0.0, 45.0, 0.0]

pytestmark = pytest.mark.timeout(120)


def _moves(lines: list[str]) -> list[str]:
    return [line for line in lines if line.split(";", 2)[-1].startswith(("EXECMOV", "EXECMVS", "EXECJAH", "EXECPAH"))]


async def test_a_stop_goes_before_the_next_poll_and_before_queued_commands(tmp_path, zenoh_endpoint):
    async with gated_arm(tmp_path, zenoh_endpoint) as cell:
        arm = cell.client.arm
        await arm.jovrd(10)
        await arm.mvj(FAR_Q)  # moving: the polls are DSTATE + JPOSF, 100 ms apart
        await cell.held(lambda line: line.endswith(";DSTATE"), "a DSTATE poll")
        queued = [asyncio.create_task(arm.get_position()), asyncio.create_task(arm.get_alarm())]
        await cell.waiting("command", 2)
        stop = asyncio.create_task(arm.stop())
        await cell.waiting("stop")
        cell.gate.release()
        assert (await stop).was_moving
        await asyncio.gather(*queued)
        after = cell.gate.since_held()
        assert after[0] == STOP_LINE, after[:4]
        assert after[1:3] == ["1;9;PPOSF", "1;1;ERROR"], after[:4]  # then the queue, in order
        await arm.wait_stop(timeout_s=20)


async def test_a_wait_move_released_by_the_end_of_the_running_move_does_not_go_out_after_a_stop(
        tmp_path, zenoh_endpoint):
    async with gated_arm(tmp_path, zenoh_endpoint) as cell:
        arm, tracker = cell.client.arm, cell.server.tracker
        await arm.jovrd(10)
        await arm.mvj(FAR_Q)
        queued = asyncio.create_task(arm.mvj(OTHER_Q, mode="wait"))
        # The DSTATE that shows the move ended: its answer releases the 'wait' move, while the
        # STOP has already asked for the line.
        await cell.held(lambda line: line.endswith(";DSTATE") and tracker.current is not None
                        and not cell.sim.snapshot().moving, "the DSTATE that ends the move")
        stop = asyncio.create_task(arm.stop())
        await cell.waiting("stop")
        cell.gate.release()
        await stop
        with pytest.raises(Refused) as refusal:
            await queued
        assert refusal.value.code == "busy" and "stop" in refusal.value.message
        await arm.wait_stop(timeout_s=20)
        after = cell.gate.since_held()
        assert after[0] == STOP_LINE, after[:4]
        assert _moves(after) == [], after  # the queued move never reached the controller


async def test_a_stop_goes_before_a_synchronised_start_holding_the_line(tmp_path, zenoh_endpoint):
    async with gated_arm(tmp_path, zenoh_endpoint) as cell:
        arm = cell.client.arm
        start_at = time.time() + 8.0  # far enough ahead that only a STOP can come first
        synchronised = asyncio.create_task(arm.command("mvj", target=OTHER_Q, start_at=start_at))
        # The move's temporary variable is written, then the line is held for the start.
        await cell.until(lambda: any(line.startswith("1;1;EXECJAH1=") for line in cell.gate.arrived)
                         and cell.arbiter.holder == "command", "the synchronised move holding the line")
        mark = len(cell.gate.arrived)
        assert (await arm.stop()).was_moving is False
        with pytest.raises(Refused) as refusal:
            await synchronised
        assert refusal.value.code == "busy" and "stop" in refusal.value.message
        after = cell.gate.arrived[mark:]
        assert STOP_LINE in after and "1;1;EXECMOV JAH1" not in cell.gate.arrived, after
        assert [line for line in after[: after.index(STOP_LINE)] if "EXEC" in line] == [], after
        state = await arm.get_state()
        assert state.stopped  # nothing moves: the held move was dropped, not sent late
        assert cell.server.model.q is not None and list(cell.server.model.q) == pytest.approx(READY_Q, abs=0.01)


async def test_a_move_asked_for_during_a_stop_is_refused_and_a_later_one_goes(tmp_path, zenoh_endpoint):
    async with gated_arm(tmp_path, zenoh_endpoint) as cell:
        arm = cell.client.arm
        await cell.held(lambda line: line.endswith(";DSTATE"), "a DSTATE poll")
        stop = asyncio.create_task(arm.stop())
        await cell.waiting("stop")
        with pytest.raises(Refused) as refusal:
            await arm.mvj(OTHER_Q)  # asked for while the STOP waits for the line
        assert refusal.value.code == "busy"
        cell.gate.release()
        await stop
        await arm.mvj(OTHER_Q)  # after the STOP: an ordinary move
        await arm.wait_stop(timeout_s=20)
        assert _moves(cell.gate.since_held()) == ["1;1;EXECJAH1=(5.000,30.000,100.000,0.000,45.000,0.000)",
                                                  "1;1;EXECMOV JAH1"]
