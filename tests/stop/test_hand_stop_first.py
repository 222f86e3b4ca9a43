"""The hand server's STOP goes out first: right behind the line of the exchange on the wire
(before its answer), before the rest of the poll cycle, before a move queued ahead of it,
before a 'wait' move, and before a synchronised start holding the line; those moves are
dropped, never sent after the STOP.
Checked on the wire (the order of lines reaching the SSC-32 simulator), with the exchange
in flight held by the test."""

from __future__ import annotations

import asyncio
import time

import numpy as np
import pytest

from armhand.client import Refused
from tests.stop.gated_cells import gated_hand

pytestmark = pytest.mark.timeout(120)


def _posture(cell, fraction: float) -> np.ndarray:
    cal = cell.server.cal
    q = cal.usable_lo + fraction * (cal.usable_hi - cal.usable_lo)
    q[0, :4] = 0.0
    return q


def _is_stop(line: str) -> bool:
    return line.startswith("STOP")


def _moves(lines: list[str]) -> list[str]:
    return [line for line in lines if line.startswith("#")]


async def test_a_stop_goes_before_the_rest_of_the_poll_cycle_and_a_queued_move(tmp_path, zenoh_endpoint):
    async with gated_hand(tmp_path, zenoh_endpoint) as cell:
        hand = cell.client.hand
        await cell.held(lambda line: line == "Q", "the first exchange of a poll cycle")
        queued = asyncio.create_task(hand.move(_posture(cell, 0.4), ms=500))
        await cell.waiting("command")
        stop = asyncio.create_task(hand.stop())
        await cell.waiting("stop")
        # The board answers lines in order: the STOP is written right behind the poll's line,
        # without waiting for that answer (still held here), and reads its own after it.
        await cell.until(lambda: any(_is_stop(line) for line in cell.gate.since_held()), "the STOP on the wire")
        cell.gate.release()
        await stop
        with pytest.raises(Refused) as refusal:
            await queued
        assert refusal.value.code == "busy" and "stop" in refusal.value.message
        after = cell.gate.since_held()
        # The held exchange is `Q` and its QP line; the STOP (one line a channel, then Q) next.
        assert after[0].startswith("QP") and _is_stop(after[1]), after[:4]
        assert _moves(after) == [], after


async def test_a_wait_move_does_not_go_out_after_a_stop(tmp_path, zenoh_endpoint):
    async with gated_hand(tmp_path, zenoh_endpoint) as cell:
        hand = cell.client.hand
        await hand.move(_posture(cell, 0.6), ms=3000)
        queued = asyncio.create_task(hand.move(_posture(cell, 0.3), ms=500, mode="wait"))
        sent = len(_moves(cell.gate.arrived))
        await cell.held(lambda line: line == "Q", "a poll while the hand moves")
        stop = asyncio.create_task(hand.stop())
        await cell.waiting("stop")
        cell.gate.release()
        assert (await stop).was_moving
        with pytest.raises(Refused) as refusal:
            await queued
        assert refusal.value.code == "busy"
        after = cell.gate.since_held()
        assert _is_stop(after[1]), after[:4]
        assert len(_moves(cell.gate.arrived)) == sent, cell.gate.arrived  # the 'wait' move never went out


async def test_a_stop_goes_before_a_synchronised_start_holding_the_line(tmp_path, zenoh_endpoint):
    async with gated_hand(tmp_path, zenoh_endpoint) as cell:
        hand = cell.client.hand
        sent = len(_moves(cell.gate.arrived))
        start_at = time.time() + 8.0  # far enough ahead that only a STOP can come first
        synchronised = asyncio.create_task(hand.command("move", q=_posture(cell, 0.5).tolist(), ms=500,
                                                        start_at=start_at))
        await cell.until(lambda: cell.arbiter.holder == "command", "the synchronised move holding the line")
        mark = len(cell.gate.arrived)
        await hand.stop()
        with pytest.raises(Refused) as refusal:
            await synchronised
        assert refusal.value.code == "busy" and "stop" in refusal.value.message
        after = cell.gate.arrived[mark:]
        assert any(_is_stop(line) for line in after), after
        assert len(_moves(cell.gate.arrived)) == sent, cell.gate.arrived  # dropped, not sent late
        assert not cell.sim.moving
