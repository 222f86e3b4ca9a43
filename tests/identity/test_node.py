"""Node.serve with an identity key: the handler sees the identity of the key each query came
on, concurrent queries each their own, and every query gets exactly one reply."""

from __future__ import annotations

import asyncio

import msgspec
import pytest

from armhand.runtime import Node
from armhand.runtime.identity import caller
from armhand.schemas import KeySpace
from armhand.schemas.common import Command
from tests.fixtures.zenoh_helpers import connect_config, listen_config
from tests.identity.identity_clients import raw_replies

KEYS = KeySpace("armhand-t-identity-node")


class Who(Command, tag="who"):
    hold_s: float = 0.0


@pytest.mark.timeout(30)
async def test_handlers_see_the_identity_of_the_key(zenoh_endpoint):
    server = await Node.open(listen_config(zenoh_endpoint), KEYS, "server")
    client = await Node.open(connect_config(zenoh_endpoint), KEYS, "client")
    calls = []

    async def handler(command: Who) -> dict:
        before = caller()
        await asyncio.sleep(command.hold_s)  # others run meanwhile: each keeps its own caller
        calls.append(before)
        return {"caller": before, "after": caller()}

    try:
        server.serve(KEYS.arm_cmd, handler, Who, ops=("who",), identity_key=KEYS.cmd_as("arm", "*"))
        async with asyncio.timeout(10):
            while not await raw_replies(client.session, KEYS.arm_cmd, {"op": "who"}):
                await asyncio.sleep(0.05)
        calls.clear()

        async def ask(key: str) -> dict:
            return msgspec.msgpack.decode(
                await client.request(key, msgspec.msgpack.encode({"op": "who", "hold_s": 0.2}))
            )

        answers = await asyncio.gather(
            ask(KEYS.arm_cmd), ask(KEYS.cmd_as("arm", "alice")), ask(KEYS.cmd_as("arm", "bob"))
        )
        assert [(a["caller"], a["after"]) for a in answers] == [(None, None), ("alice", "alice"), ("bob", "bob")]

        for key in (KEYS.cmd_as("arm", "*"), f"{KEYS.arm_cmd}/**", f"{KEYS.arm_cmd}/as/_x", f"{KEYS.prefix}/**"):
            replies = await raw_replies(client.session, key, {"op": "who"})
            assert [r.get("code") for r in replies] == ["forbidden"], (key, replies)
        assert sorted(calls, key=str) == [None, "alice", "bob"]  # the refused ones never reached the handler
    finally:
        client.close()
        server.close()
