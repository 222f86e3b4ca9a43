"""The runtime over two real Zenoh sessions on loopback."""

from __future__ import annotations

import asyncio
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import msgpack
import pytest

from armhand.runtime import Node, NoService, Refused, RequestTimeout
from armhand.schemas import KeySpace, decode_plain, ops_of
from armhand.schemas.arm import ARM_COMMANDS, ArmCommand, ArmState, Cntl
from tests.fixtures.zenoh_helpers import cli_flags, connect_config, listen_config

HERE = Path(__file__).parent

pytestmark = pytest.mark.timeout(30)


async def _pair(endpoint: str) -> tuple[Node, Node]:
    keys = KeySpace("armhand-test")
    server = await Node.open(listen_config(endpoint), keys, "server")
    client = await Node.open(connect_config(endpoint), keys, "client")
    await asyncio.sleep(0.3)  # let the sessions find each other
    return server, client


async def test_query_ok_refused_raising_and_bad_request(zenoh_endpoint):
    server, client = await _pair(zenoh_endpoint)
    calls = []

    async def handle(command):
        calls.append(command)
        if isinstance(command, Cntl) and command.on:
            return {"control": True}
        if isinstance(command, Cntl):
            raise Refused("busy", "controller is moving")
        raise RuntimeError("boom")

    try:
        server.serve("armhand-test/arm/cmd", handle, ArmCommand, ops=ops_of(*ARM_COMMANDS))
        await asyncio.sleep(0.2)
        ok = decode_plain(await client.request("armhand-test/arm/cmd", msgpack.packb({"op": "cntl", "on": True})))
        assert ok == {"ok": True, "control": True}

        with pytest.raises(Refused) as refused:
            await client.request("armhand-test/arm/cmd", msgpack.packb({"op": "cntl", "on": False}))
        assert refused.value.code == "busy" and "moving" in refused.value.message

        with pytest.raises(Refused) as internal:
            await client.request("armhand-test/arm/cmd", msgpack.packb({"op": "stop"}))
        assert internal.value.code == "internal" and "boom" in internal.value.message

        with pytest.raises(Refused) as bad:
            await client.request("armhand-test/arm/cmd", msgpack.packb({"op": "warp"}))
        assert bad.value.code == "bad_request" and "accepted ops" in bad.value.message

        with pytest.raises(Refused) as empty:
            await client.request("armhand-test/arm/cmd", b"")
        assert empty.value.code == "bad_request"
        assert len(calls) == 3  # the bad requests never reached the handler
    finally:
        client.close()
        server.close()


async def test_no_service_is_told_apart_from_timeout(zenoh_endpoint):
    server, client = await _pair(zenoh_endpoint)

    async def slow(command):
        await asyncio.sleep(5)

    try:
        started = time.monotonic()
        with pytest.raises(NoService):
            await client.request("armhand-test/nobody/cmd", b"\x80", timeout=2.0)
        assert time.monotonic() - started < 1.5  # answered at once, not after the timeout

        server.serve("armhand-test/slow/cmd", slow, ArmCommand)
        await asyncio.sleep(0.2)
        with pytest.raises(RequestTimeout):
            await client.request("armhand-test/slow/cmd", msgpack.packb({"op": "stop"}), timeout=0.5)
    finally:
        await server.drain()
        client.close()
        server.close()


async def test_publisher_stamps_and_subscription_reaches_the_loop(zenoh_endpoint):
    server, client = await _pair(zenoh_endpoint)
    got: asyncio.Queue = asyncio.Queue()
    loop_thread = []

    def on_sample(key, payload):
        loop_thread.append(asyncio.get_running_loop() is not None)
        got.put_nowait((key, decode_plain(payload)))

    try:
        client.subscribe("armhand-test/arm/state", on_sample)
        publisher = server.publisher("armhand-test/arm/state")
        await asyncio.sleep(0.3)
        for _ in range(3):
            publisher.publish(ArmState(connected=True))
        messages = [await asyncio.wait_for(got.get(), 5) for _ in range(3)]
        assert [m["seq"] for _, m in messages] == [1, 2, 3]
        assert {m["run"] for _, m in messages} == {server.run_id}
        assert all(abs(m["t"] - time.time()) < 5 and m["v"] == 1 for _, m in messages)
        assert all(loop_thread)
    finally:
        client.close()
        server.close()


@pytest.fixture
def echo_process(zenoh_endpoint):
    """echo_service.py serving on `zenoh_endpoint`, ready; killed at the end if still running."""
    process = subprocess.Popen(
        [sys.executable, str(HERE / "echo_service.py"), "--prefix", "armhand-test",
         *cli_flags(zenoh_endpoint, listen=True)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )
    try:
        assert process.stdout.readline().strip() == "ready"
        yield process
    finally:
        if process.poll() is None:
            process.kill()
        process.wait()


async def test_liveliness_token_follows_the_process_and_sigterm_exits_fast(zenoh_endpoint, echo_process):
    process = echo_process
    client = await Node.open(connect_config(zenoh_endpoint), KeySpace("armhand-test"), "client")
    changes: asyncio.Queue = asyncio.Queue()
    try:
        client.watch_alive("armhand-test/alive/*", lambda key, alive: changes.put_nowait((key, alive)))
        assert await asyncio.wait_for(changes.get(), 10) == ("armhand-test/alive/echo", True)
        reply = decode_plain(await client.request("armhand-test/echo", msgpack.packb({"op": "echo", "text": "hi"})))
        assert reply == {"ok": True, "text": "hi"}

        started = time.monotonic()
        process.send_signal(signal.SIGTERM)
        assert await asyncio.wait_for(changes.get(), 5) == ("armhand-test/alive/echo", False)
        code = await asyncio.get_running_loop().run_in_executor(None, process.wait, 5)
        assert code == 0
        assert time.monotonic() - started < 2.0
    finally:
        client.close()



async def test_token_disappears_when_the_process_is_killed(zenoh_endpoint, echo_process):
    process = echo_process
    client = await Node.open(connect_config(zenoh_endpoint), KeySpace("armhand-test"), "client")
    changes: asyncio.Queue = asyncio.Queue()
    try:
        client.watch_alive("armhand-test/alive/*", lambda key, alive: changes.put_nowait((key, alive)))
        assert (await asyncio.wait_for(changes.get(), 10))[1] is True
        os.kill(process.pid, signal.SIGKILL)
        assert await asyncio.wait_for(changes.get(), 5) == ("armhand-test/alive/echo", False)
    finally:
        client.close()

