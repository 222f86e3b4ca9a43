"""The hand's events, as a subscriber on another Zenoh session sees them: the same kinds as
the arm's for the same things (accepted, refused, started, done, stopped, error), and each
one already received when the reply of the op that caused it arrives."""

from __future__ import annotations

import asyncio
import math
from collections.abc import Callable

import numpy as np
import pytest

from armhand.client import Refused
from armhand.hand.calibration_file import default_calibration
from tests.fixtures.hand_cell import HandCell, hand_cell

pytestmark = pytest.mark.timeout(60)

CAL = default_calibration()
NAN = math.nan


class Events:
    """Every hand event since `listen`, in arrival order."""

    def __init__(self) -> None:
        self.seen: list[dict] = []

    def kinds(self, since: int = 0) -> list[tuple[str, str | None]]:
        return [(e["kind"], e["op"]) for e in self.seen[since:]]

    def of(self, kind: str, op: str, since: int = 0) -> list[dict]:
        return [e for e in self.seen[since:] if e["kind"] == kind and e["op"] == op]

    async def wait_for(self, found: Callable[[], object], timeout: float = 5.0) -> None:
        async with asyncio.timeout(timeout):
            while not found():
                await asyncio.sleep(0.01)


async def listen(cell: HandCell) -> Events:
    """Subscribe, then make the server publish once and wait for it: from then on the
    subscription reaches the server, so no event of the test is published before it."""
    events = Events()
    cell.client.hand.subscribe(events.seen.append, events=True)
    async with asyncio.timeout(5):
        while not events.of("stopped", "stop"):
            await cell.client.hand.stop()
            await asyncio.sleep(0.05)
    return events


def one_joint(finger: int, joint: int, angle: float) -> np.ndarray:
    q = np.full((4, 5), NAN)
    q[joint - 1, finger - 1] = angle
    return q


async def test_a_move_is_accepted_with_its_plan_before_its_reply_then_started_and_done(tmp_path, zenoh_endpoint):
    async with hand_cell(tmp_path, zenoh_endpoint) as cell:
        events = await listen(cell)
        mark = len(events.seen)
        reply = await cell.client.hand.move(one_joint(4, 2, 0.0), ms=150, clamp=True)  # 0 deg: past the range end
        (accepted,) = events.of("accepted", "move", mark)  # already here when the reply is
        lo, _ = CAL.usable_range(4, 2)
        assert accepted["data"]["ms"] == 150 and accepted["data"]["channels"] == [CAL.channel_of(4, 2)]
        (clamped,) = accepted["data"]["clamped"]
        assert (clamped["finger"], clamped["joint"], clamped["asked"]) == (4, 2, 0.0)
        assert clamped["used"] == pytest.approx(lo) == reply.clamped[0].used
        await events.wait_for(lambda: events.of("done", "move", mark))
        assert events.kinds(mark) == [("accepted", "move"), ("started", "move"), ("done", "move")]


async def test_move_pulses_is_accepted_like_a_move(tmp_path, zenoh_endpoint):
    async with hand_cell(tmp_path, zenoh_endpoint) as cell:
        events = await listen(cell)
        mark = len(events.seen)
        await cell.client.hand.move_pulses({7: 1600, 8: 1400}, ms=100)
        (accepted,) = events.of("accepted", "move_pulses", mark)
        assert accepted["data"] == {"ms": 100, "channels": [7, 8], "clamped": []}
        await events.wait_for(lambda: events.of("done", "move_pulses", mark))


async def test_refusals_are_refused_events_received_before_the_refusal(tmp_path, zenoh_endpoint):
    async with hand_cell(tmp_path, zenoh_endpoint) as cell:
        events = await listen(cell)
        mark = len(events.seen)
        with pytest.raises(Refused) as error:
            await cell.client.hand.move(one_joint(1, 2, 90.0))  # index q2 at 90 deg needs 300 us
        assert error.value.code == "out_of_range"
        (refused,) = events.of("refused", "move", mark)
        assert refused["level"] == "warning" and refused["data"] == {"code": "out_of_range"}
        assert refused["message"] == error.value.message

        await cell.client.hand.move(one_joint(2, 2, 80.0), ms=2000)
        with pytest.raises(Refused) as error:
            await cell.client.hand.move(one_joint(2, 2, 10.0), ms=100)
        assert error.value.code == "busy"
        assert events.of("refused", "move", mark)[-1]["data"] == {"code": "busy"}
        assert not events.of("accepted", "move", mark)[1:]  # only the first move was accepted


async def test_stop_is_accepted_and_stopped_and_reads_announce_nothing(tmp_path, zenoh_endpoint):
    async with hand_cell(tmp_path, zenoh_endpoint) as cell:
        events = await listen(cell)
        await cell.client.hand.move(one_joint(2, 2, 80.0), ms=2000)
        mark = len(events.seen)
        reply = await cell.client.hand.stop()
        assert reply.was_moving is True
        assert events.kinds(mark) == [("stopped", "stop"), ("accepted", "stop")]
        assert events.of("accepted", "stop", mark)[0]["data"] == {"was_moving": True}

        mark = len(events.seen)
        await cell.client.hand.get_state()
        await cell.client.hand.limits()
        await cell.client.hand.wait_stop(timeout_s=5)
        await cell.client.hand.stop()  # a write after the reads: every event before it is in
        assert events.kinds(mark) == [("stopped", "stop"), ("accepted", "stop")]


async def test_a_move_cut_by_the_lost_line_is_an_error_not_done(tmp_path, zenoh_endpoint):
    async with hand_cell(tmp_path, zenoh_endpoint) as cell:
        events = await listen(cell)
        mark = len(events.seen)
        await cell.client.hand.move(one_joint(2, 2, 80.0), ms=3000)
        await cell.sim.stop()  # the cable is pulled mid-move
        await events.wait_for(lambda: events.of("disconnected", None, mark), timeout=10)
        (error,) = events.of("error", "move", mark)
        assert error["level"] == "error" and "whether the hand finished it is unknown" in error["message"]
        assert not events.of("done", "move", mark)
        kinds = events.kinds(mark)
        assert kinds.index(("error", "move")) < kinds.index(("disconnected", None))
