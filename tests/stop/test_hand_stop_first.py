"""The hand server's STOP goes out first: right behind the lines of the exchange on the wire
(before its answer, and behind a move already written there; a poll still handing over its
lines is cut there), before a move queued ahead
of it, before a 'wait' move, and before a synchronised start waiting for its moment; those
moves are dropped, never sent after the STOP.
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


def _is_poll(line: str) -> bool:
    return line.startswith("QP")


def _after_the_poll(lines: list[str]) -> int:
    """Where the held poll's own lines end in `lines` (the lines after its first): its other
    QP lines, and its Q if a command did not cut it first."""
    end = 0
    while end < len(lines) and _is_poll(lines[end]):
        end += 1
    return end + 1 if end < len(lines) and lines[end] == "Q" else end


async def test_a_stop_during_a_poll_goes_out_before_its_answer_and_drops_a_queued_move(tmp_path, zenoh_endpoint):
    async with gated_hand(tmp_path, zenoh_endpoint) as cell:
        hand = cell.client.hand
        await cell.held(_is_poll, "a poll's QP line")
        # The board has not answered the poll (held here): a first move is written right
        # behind the poll's lines, a second one queues behind it, the STOP goes behind the
        # first and drops the second.
        first = asyncio.create_task(hand.move(_posture(cell, 0.4), ms=500))
        await cell.until(lambda: _moves(cell.gate.since_held()) != [], "the first move on the wire")
        queued = asyncio.create_task(hand.move(_posture(cell, 0.6), ms=500))
        await cell.waiting("command")
        stop = asyncio.create_task(hand.stop())
        await cell.until(lambda: any(_is_stop(line) for line in cell.gate.since_held()), "the STOP on the wire")
        assert cell.gate.holding.is_set()  # all of it before the poll's answer
        cell.gate.release()
        assert (await first)["ok"]
        await stop
        with pytest.raises(Refused) as refusal:
            await queued
        assert refusal.value.code == "busy" and "stop" in refusal.value.message
        after = cell.gate.since_held()
        # The rest of the held poll (QP lines it handed over before the move cut it, or its Q
        # if it had finished), the first move and its Q, then the STOP (one line a channel, then Q).
        move = _after_the_poll(after)
        assert after[move].startswith("#") and after[move + 1] == "Q" and _is_stop(after[move + 2]), after[:move + 4]
        assert len(_moves(after)) == 1, after
        assert not cell.sim.moving


async def test_a_wait_move_does_not_go_out_after_a_stop(tmp_path, zenoh_endpoint):
    async with gated_hand(tmp_path, zenoh_endpoint) as cell:
        hand = cell.client.hand
        await hand.move(_posture(cell, 0.6), ms=3000)
        queued = asyncio.create_task(hand.move(_posture(cell, 0.3), ms=500, mode="wait"))
        sent = len(_moves(cell.gate.arrived))
        await cell.held(_is_poll, "a poll while the hand moves")
        stop = asyncio.create_task(hand.stop())
        await cell.until(lambda: any(_is_stop(line) for line in cell.gate.since_held()), "the STOP on the wire")
        cell.gate.release()
        assert (await stop).was_moving
        with pytest.raises(Refused) as refusal:
            await queued
        assert refusal.value.code == "busy"
        after = cell.gate.since_held()
        assert _is_stop(after[_after_the_poll(after)]), after[:4]
        assert len(_moves(cell.gate.arrived)) == sent, cell.gate.arrived  # the 'wait' move never went out


async def test_a_stop_goes_before_a_synchronised_start_holding_the_line(tmp_path, zenoh_endpoint):
    async with gated_hand(tmp_path, zenoh_endpoint) as cell:
        hand = cell.client.hand
        sent = len(_moves(cell.gate.arrived))
        start_at = time.time() + 8.0  # far enough ahead that only a STOP can come first
        synchronised = asyncio.create_task(hand.command("move", q=_posture(cell, 0.5).tolist(), ms=500,
                                                        start_at=start_at))
        await cell.until(lambda: cell.server.line.starts.reserved == 1, "the synchronised move waiting for its moment")
        mark = len(cell.gate.arrived)
        await hand.stop()
        with pytest.raises(Refused) as refusal:
            await synchronised
        assert refusal.value.code == "busy" and "stop" in refusal.value.message
        after = cell.gate.arrived[mark:]
        assert any(_is_stop(line) for line in after), after
        assert len(_moves(cell.gate.arrived)) == sent, cell.gate.arrived  # dropped, not sent late
        assert not cell.sim.moving
