"""A service's liveliness token means it answers: the token comes only once its command
queryables are declared, so the first request of a client that saw it gets a reply."""

from __future__ import annotations

import asyncio

import msgpack
import pytest

from armhand.runtime import Node
from armhand.schemas import KeySpace, decode_plain, ops_of
from armhand.schemas.arm import ARM_COMMANDS, ArmCommand
from tests.fixtures.zenoh_helpers import connect_config, listen_config

pytestmark = pytest.mark.timeout(30)
KEYS = KeySpace("armhand-alive")


async def _answer(command):
    return {"op": type(command).__struct_config__.tag}


async def test_the_token_waits_for_the_queryables_and_then_they_answer(zenoh_endpoint):
    service = await Node.open(listen_config(zenoh_endpoint), KEYS, "svc")
    client = await Node.open(connect_config(zenoh_endpoint), KEYS, "client")
    seen: list[tuple[str, bool]] = []
    arrived = asyncio.Event()

    def on_alive(key: str, alive: bool) -> None:
        seen.append((key, alive))
        arrived.set()

    try:
        client.watch_alive(KEYS.alive("*"), on_alive)
        service.declare_alive_once_serving("svc")
        # Nothing is served yet: however long we give it, no token arrives.
        with pytest.raises(TimeoutError):
            async with asyncio.timeout(1.0):
                await arrived.wait()
        assert seen == []

        service.serve(KEYS.arm_cmd, _answer, ArmCommand, ops=ops_of(*ARM_COMMANDS),
                      identity_key=KEYS.cmd_as("arm", "*"))
        async with asyncio.timeout(10):
            await arrived.wait()
        assert seen == [(KEYS.alive("svc"), True)]
        # The moment the token is seen, both keys answer (no retry, no "nothing serves").
        for key in (KEYS.arm_cmd, KEYS.cmd_as("arm", "alice")):
            reply = decode_plain(await client.request(key, msgpack.packb({"op": "get_state"}), timeout=5))
            assert reply == {"ok": True, "op": "get_state"}
    finally:
        client.close()
        service.close()


async def test_a_node_already_serving_declares_at_once(zenoh_endpoint):
    service = await Node.open(listen_config(zenoh_endpoint), KEYS, "svc")
    try:
        service.serve(KEYS.hand_cmd, _answer, ArmCommand, ops=ops_of(*ARM_COMMANDS))
        await asyncio.sleep(0)  # the loop turn on which a pending token would be declared
        tokens_before = sum(type(d).__name__ == "LivelinessToken" for d in service._declared)
        service.declare_alive_once_serving("svc")
        tokens_after = sum(type(d).__name__ == "LivelinessToken" for d in service._declared)
        assert (tokens_before, tokens_after) == (0, 1)
    finally:
        service.close()
