"""The Python client checks a request against the wire contract before it sends it: a wrong
field type is refused `bad_request` on the client, and the service never sees the query."""

from __future__ import annotations

import asyncio

import pytest

from armhand.client.cell import Cell
from armhand.runtime import Node, Refused
from armhand.schemas import KeySpace
from tests.fixtures.zenoh_helpers import connect_config, listen_config

pytestmark = pytest.mark.timeout(30)
KEYS = KeySpace("armhand-typed")


@pytest.fixture
async def service_and_cell(zenoh_endpoint):
    """A stand-in service that counts every query on the arm's, hand's and coordinator's
    command keys and answers ok, and a client Cell."""
    service = await Node.open(listen_config(zenoh_endpoint), KEYS, "stand-in")
    received: list[str] = []

    def count(query) -> None:  # Zenoh thread: record, answer, finalise
        received.append(str(query.key_expr))
        query.reply(query.key_expr, b"\x81\xa2ok\xc3")  # {"ok": true}
        query.drop()

    for key in (KEYS.arm_cmd, KEYS.hand_cmd, KEYS.coord_cmd):
        service.session.declare_queryable(key, count, complete=True)
    cell = Cell(await Node.open(connect_config(zenoh_endpoint), KEYS, "client"))
    await asyncio.sleep(0.3)  # let the sessions find each other
    try:
        yield cell, received
    finally:
        cell.close()
        service.close()


@pytest.mark.parametrize("call", [
    lambda cell: cell.arm.ovrd("fast"),                        # value: a number
    lambda cell: cell.arm.mvj([0, 30, "100", 0, 45, 0]),       # six numbers
    lambda cell: cell.arm.mov([300, 0, 400, 180, 0, 180], mode="later"),
    lambda cell: cell.arm.command("teleport"),                 # no such op
    lambda cell: cell.hand.move([[0] * 5] * 4, ms="slow"),
    lambda cell: cell.coord.run(name=42),
], ids=["ovrd-str", "mvj-str-joint", "mov-bad-mode", "unknown-op", "hand-ms-str", "coord-name-int"])
async def test_a_wrong_field_is_refused_before_anything_is_sent(service_and_cell, call):
    cell, received = service_and_cell
    with pytest.raises(Refused) as refused:
        await call(cell)
    assert refused.value.code == "bad_request"
    assert "nothing reached" in refused.value.message
    assert received == []


async def test_a_good_request_is_sent(service_and_cell):
    cell, received = service_and_cell
    assert (await cell.arm.ovrd(50))["ok"]
    assert (await cell.hand.stop())["ok"]
    assert received == [KEYS.arm_cmd, KEYS.hand_cmd]
