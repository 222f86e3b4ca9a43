"""The motion lease against the real arm and hand servers (processes) and the simulators
(this process), with no identity anywhere (the plain keys, P/lease/<id> tokens): gating of
others' moves, and the dead-man stop when the holder's liveliness token goes away. The same
under identities: tests/identity.

On the folder's one cell (conftest.py; the coordinator runs there too, and holds no lease
while no sequence runs): each test leaves no lease held (released, or freed by its holder
vanishing)."""

from __future__ import annotations

import asyncio
import math

import pytest

from armhand.client.cell import Cell
from armhand.client.connection import open_node
from armhand.client.lease import lease
from armhand.runtime import Refused
from tests.fixtures.whole_cell import SimulatedCellHarness, ready_from_anywhere

pytestmark = [pytest.mark.cell, pytest.mark.timeout(90), pytest.mark.asyncio(loop_scope="package")]

FAR = [[-20.0, 40.0, 90.0, 0.0, 45.0, 0.0], [30.0, 20.0, 110.0, 20.0, 30.0, 30.0]]


async def _ready(cell: SimulatedCellHarness) -> None:
    # Slow: a FAR leg takes seconds, long enough to lose the holder mid-move.
    await ready_from_anywhere(cell, jovrd=15)


async def _hand_poses(cell: SimulatedCellHarness) -> list[list[list[float | None]]]:
    limits = await cell.client.hand.limits()
    def at(f: float):
        return [
            [
                None if math.isnan(lo) or math.isnan(hi) or lo == hi else lo + f * (hi - lo)
                for lo, hi in zip(los, his, strict=False)
            ]
            for los, his in zip(limits["lo"], limits["hi"], strict=False)
        ]

    return [at(0.2), at(0.8)]


async def _second_client(cell: SimulatedCellHarness, name: str) -> Cell:
    return Cell(await open_node(prefix=cell.supervisor.prefix, connect=[cell.supervisor.endpoint],
                                multicast_scouting=False, mode="client", name=name))


async def _forbidden(call) -> Refused:
    with pytest.raises(Refused) as error:
        await call
    assert error.value.code == "forbidden", error.value.message
    return error.value


async def _wait(predicate, timeout: float) -> None:
    async with asyncio.timeout(timeout):
        while not predicate():
            await asyncio.sleep(0.01)


async def _both_at_first_poses(cell: SimulatedCellHarness):
    """The cell ready, the arm at FAR[0] and the hand at the first shape, both stopped,
    moved by the harness's client (nobody holds a lease): (that client, the hand shapes)."""
    await _ready(cell)
    b = cell.client
    shapes = await _hand_poses(cell)
    await b.arm.mvj(FAR[0], mode="wait")
    await b.hand.move(shapes[0], ms=300, mode="wait")
    await b.arm.wait_stop()
    await b.hand.wait_stop()  # a move `now` after this would be refused busy while it still moved
    return b, shapes


async def test_gating_while_a_lease_is_held_and_open_without_one(cell: SimulatedCellHarness):
    # (1) nobody holds a lease: moves work as ever.
    b, shapes = await _both_at_first_poses(cell)

    a = await _second_client(cell, "client-a")
    try:
        with pytest.raises(Refused) as no_token:
            await a.arm.acquire("A")  # no token P/lease/A yet
        assert no_token.value.code == "not_ready" and "lease/A" in no_token.value.message
        async with lease(a, "A"):
            await a.arm.acquire("A")  # the holder may acquire again
            arm_before, hand_before = len(cell.arm_motions()), len(cell.hand_moves())
            # (2) B's moves are refused naming A, with or without a client id; nothing is sent.
            for call in (b.arm.mvj(FAR[1]), b.arm.command("mvj", target=FAR[1], client="B"),
                         b.arm.mov("P_CURR"), b.hand.move(shapes[1], ms=300),
                         b.hand.command("move", q=shapes[1], client="B"), b.hand.move_pulses({0: 1500})):
                assert "'A'" in (await _forbidden(call)).message
            await _forbidden(b.arm.acquire("B"))
            await _forbidden(b.hand.release("B"))
            await asyncio.sleep(0.3)  # anything sent would have started by now
            assert (len(cell.arm_motions()), len(cell.hand_moves())) == (arm_before, hand_before)
            # The holder's moves (the client library adds client="A") go through.
            await a.arm.mvj(FAR[1], mode="wait")
            await a.hand.move(shapes[1], ms=300, mode="wait")
            await a.arm.wait_stop()
            assert len(cell.arm_motions()) == arm_before + 1 and len(cell.hand_moves()) == hand_before + 1
            assert (await b.arm.stop())["ok"]  # stop stays open to everyone
        # Released: B moves again.
        await b.arm.mvj(FAR[0], mode="wait")
        await b.hand.move(shapes[0], ms=300, mode="wait")
    finally:
        a.close()


async def test_holder_vanishing_mid_move_stops_both_devices_and_frees_the_lease(cell: SimulatedCellHarness):
    b, shapes = await _both_at_first_poses(cell)
    events: list[dict] = []
    subscriptions = [device.subscribe(lambda e: events.append(e) if e.get("kind") == "lease" else None, events=True)
                     for device in (b.arm, b.hand)]

    a = await _second_client(cell, "client-a")  # A's own session: closing it is A vanishing
    a.node.declare_token(a.connection.keys.lease("A"))
    await a.arm.acquire("A")
    await a.hand.acquire("A")
    await a.arm.command("mvj", target=FAR[1], client="A")
    await a.hand.command("move", q=shapes[1], ms=6000, client="A")
    await _wait(lambda: cell.cr1.snapshot().moving and cell.ssc32.moving, 5)

    a.close()  # the token goes with the session
    gone = asyncio.get_running_loop().time()
    await _wait(lambda: not cell.cr1.snapshot().moving and not cell.ssc32.moving, 2.0)
    assert asyncio.get_running_loop().time() - gone < 2.0
    assert cell.cr1.controller.motions[-1].stopped  # cut short, not finished
    await _wait(lambda: len([e for e in events if e["level"] == "error"]) >= 2, 2.0)
    lost = [e for e in events if e["level"] == "error"]
    assert all("'A'" in e["message"] and "vanished" in e["message"] for e in lost), lost

    # The lease is free again: B moves.
    await b.arm.wait_stop()
    await b.arm.mvj(FAR[0])
    await b.hand.move(shapes[0], ms=300)
    for subscription in subscriptions:
        subscription.undeclare()
