"""The Python client checks a request against the wire contract before it sends it: a wrong
field type is refused `bad_request` on the client, and the service never sees the query.
What it sends is its command struct, what it returns the reply struct that command names,
and it waits as long as the command says. Here against a stand-in service on a real Zenoh
session (loopback) that decodes each query as the servers do and records it."""

from __future__ import annotations

import asyncio
import threading
from dataclasses import dataclass, field

import pytest

from armhand.client import UnexpectedReply
from armhand.client.cell import Cell
from armhand.runtime import Node, NoService, Refused, RequestTimeout
from armhand.schemas import KeySpace, decode, encode
from armhand.schemas.arm import ARM, Mov, MoveReply, Mvs, Ovrd, OvrdReply, Stop, StopReply
from armhand.schemas.common import Command
from armhand.schemas.coord import (
    CoordCommand,
    CoordState,
    CoordStatus,
    CoordStatusReply,
    CoordStop,
    CoordStopReply,
    Run,
    RunReply,
)
from armhand.schemas.hand import HAND, HandMoveReply, HandStop, Move
from tests.fixtures.zenoh_helpers import connect_config, listen_config

pytestmark = pytest.mark.timeout(30)
KEYS = KeySpace("armhand-typed")
OPEN_HAND = [[0.0] * 5] * 4
# What the stand-in answers; any other op gets a bare {"ok": true}, which is no op's reply.
ANSWERS = {
    Ovrd: lambda c: OvrdReply(ovrd=c.value),
    Stop: lambda c: StopReply(was_moving=False),
    Mov: lambda c: MoveReply(predicted_s=1.0),
    Mvs: lambda c: MoveReply(predicted_s=1.0),
    HandStop: lambda c: StopReply(was_moving=True),
    Move: lambda c: HandMoveReply(ms=c.ms or 0),
    Run: lambda c: RunReply(sequence=c.name, steps=3, predicted_s=2.0),
    CoordStop: lambda c: CoordStopReply(was_running=False),
    CoordStatus: lambda c: CoordStatusReply(state=CoordState(state="idle")),
}


READY_KEY = f"{KEYS.prefix}/stand-in/ready"


async def sessions_met(node: Node) -> None:
    """Until the stand-in answers on READY_KEY (nothing serves it before the sessions meet)."""
    async with asyncio.timeout(10):
        while True:
            try:
                await node.request(READY_KEY, b"", timeout=0.1)
                return
            except (NoService, RequestTimeout):
                await asyncio.sleep(0.01)


@dataclass
class StandIn:
    received: list[tuple[str, Command]] = field(default_factory=list)
    late_s: dict[type, float] = field(default_factory=dict)  # answer these ops this late
    timers: list[threading.Timer] = field(default_factory=list)

    def commands(self) -> list[Command]:
        return [command for _key, command in self.received]


@pytest.fixture
async def service_and_cell(zenoh_endpoint):
    """The stand-in on the arm's, hand's and coordinator's command keys, and a client Cell
    whose connection waits 1 s unless a command asks for longer."""
    service = await Node.open(listen_config(zenoh_endpoint), KEYS, "stand-in")
    stand_in = StandIn()

    def serve(key: str, union) -> None:
        def on_query(query) -> None:  # Zenoh thread: decode as the server would, record, answer
            command = decode(query.payload.to_bytes(), union)
            stand_in.received.append((key, command))
            answer = ANSWERS.get(type(command), lambda c: {"ok": True})(command)

            def reply() -> None:
                query.reply(query.key_expr, encode(answer))
                query.drop()

            late = stand_in.late_s.get(type(command))
            if late:
                timer = threading.Timer(late, reply)
                stand_in.timers.append(timer)
                timer.start()
            else:
                reply()

        service.session.declare_queryable(key, on_query, complete=True)

    serve(KEYS.arm_cmd, ARM.union)
    serve(KEYS.hand_cmd, HAND.union)
    serve(KEYS.coord_cmd, CoordCommand)

    def on_ready(query) -> None:  # Zenoh thread
        query.reply(query.key_expr, b"")
        query.drop()

    # Declared after the command keys, on the same session: once the client is answered here,
    # the declarations before it have reached the client too.
    service.session.declare_queryable(READY_KEY, on_ready, complete=True)
    cell = Cell(await Node.open(connect_config(zenoh_endpoint), KEYS, "client"), timeout=1.0)
    await sessions_met(cell.node)
    try:
        yield cell, stand_in
    finally:
        cell.close()
        for timer in stand_in.timers:  # late answers go out before the service closes
            timer.join()
        service.close()


@pytest.mark.parametrize("call", [
    lambda cell: cell.arm.ovrd("fast"),                        # value: a number
    lambda cell: cell.arm.mvj([0, 30, "100", 0, 45, 0]),       # six numbers
    lambda cell: cell.arm.mov([300, 0, 400, 180, 0, 180], mode="later"),
    lambda cell: cell.arm.set_position("P 1", current=True),   # the struct's own check
    lambda cell: cell.arm.command("teleport"),                 # no such op
    lambda cell: cell.arm.command("cntl"),                     # a required field missing
    lambda cell: cell.arm.command("get_flag", verbose=True),   # a field the op does not have
    lambda cell: cell.arm.send(Ovrd(value="fast")),            # a struct built by the caller
    lambda cell: cell.arm.wait_stop(timeout_s=-1),
    lambda cell: cell.hand.move(OPEN_HAND, ms="slow"),
    lambda cell: cell.hand.move("open"),                       # not a matrix
    lambda cell: cell.coord.run(name=42),
    lambda cell: cell.coord.run(),                             # neither a sequence nor a name
], ids=["ovrd-str", "mvj-str-joint", "mov-bad-mode", "bad-variable-name", "unknown-op", "missing-field",
        "unknown-field", "prebuilt-struct", "negative-wait", "hand-ms-str", "hand-not-a-matrix", "coord-name-int",
        "coord-nothing-to-run"])
async def test_a_wrong_field_is_refused_before_anything_is_sent(service_and_cell, call):
    cell, stand_in = service_and_cell
    with pytest.raises(Refused) as refused:
        await call(cell)
    assert refused.value.code == "bad_request"
    assert "nothing reached" in refused.value.message
    assert stand_in.received == []


async def test_a_reply_is_the_struct_its_command_names(service_and_cell):
    cell, stand_in = service_and_cell
    reply = await cell.arm.ovrd(50.0)  # a whole percentage travels as an integer
    assert isinstance(reply, OvrdReply)
    assert reply.ovrd == reply["ovrd"] == 50
    assert reply.to_dict() == {"ok": True, "ovrd": 50}
    assert isinstance(await cell.arm.command("stop"), StopReply)
    assert (await cell.hand.stop()).was_moving is True
    assert await cell.hand.send(HandStop()) == StopReply(was_moving=True)
    run = await cell.coord.run(name="pick")
    assert isinstance(run, RunReply) and (run.sequence, run.steps) == ("pick", 3)
    assert isinstance(await cell.coord.stop(), CoordStopReply)
    assert (await cell.coord.status())["state"] == "idle"  # the CoordState, as a map
    assert [key for key, _ in stand_in.received] == [KEYS.arm_cmd] * 2 + [KEYS.hand_cmd] * 2 + [KEYS.coord_cmd] * 3
    assert stand_in.commands()[:4] == [Ovrd(value=50), Stop(), HandStop(), HandStop()]


async def test_an_answer_that_is_not_the_ops_reply_is_an_unexpected_reply(service_and_cell):
    cell, stand_in = service_and_cell
    with pytest.raises(UnexpectedReply) as unexpected:
        await cell.arm.get_flag()  # answered {"ok": true}: FlagReply needs its flag
    assert "get_flag" in str(unexpected.value) and "FlagReply" in str(unexpected.value)
    assert len(stand_in.received) == 1  # it was sent: the server may have acted on it


async def test_moves_carry_the_lease_the_connection_holds(service_and_cell):
    cell, stand_in = service_and_cell
    cell.connection.lease_client = "operator-1"
    await cell.arm.mov("P1")
    await cell.arm.send(Mov(target="P2"))
    await cell.arm.send(Mov(target="P3", client="someone-else"))  # named by the caller: kept
    await cell.arm.command("mvs", target="P4")
    await cell.hand.move(OPEN_HAND, ms=500)
    await cell.arm.ovrd(40)  # not a move: nothing to carry
    cell.connection.lease_client = None
    await cell.arm.mov("P5")
    moves = [c for c in stand_in.commands() if type(c).motion]
    assert [m.client for m in moves] == ["operator-1", "operator-1", "someone-else", "operator-1", "operator-1", None]


async def test_the_reply_wait_is_the_commands_own(service_and_cell):
    """The connection waits 1 s; a move in mode 'wait' is answered only once the running move
    has ended, and its command asks for minutes: an answer 2 s late still arrives."""
    cell, stand_in = service_and_cell
    stand_in.late_s[Mvs] = 2.0
    assert Mvs(target="P1", mode="wait").reply_timeout_s() > 60
    assert isinstance(await cell.arm.mvs("P1", mode="wait"), MoveReply)
    with pytest.raises(RequestTimeout):
        await cell.arm.mvs("P1")  # no mode: the connection's 1 s
    with pytest.raises(RequestTimeout):
        await cell.arm.command("mvs", timeout=1.0, target="P1", mode="wait")  # the caller's own limit wins
