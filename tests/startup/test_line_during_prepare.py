"""The arm server opens its line and handshakes while its kernels load, but tells nothing
(no state, no event, no liveliness) until it serves; then the `connected` event and a
connected state come at once, and a command sent on seeing them is answered."""

from __future__ import annotations

import asyncio

import pytest

import armhand.arm.server.device as arm_device
from armhand.arm.server import ArmServer
from armhand.arm.simulator import CR1Simulator
from armhand.client import Cell
from armhand.runtime import Node
from armhand.schemas import KeySpace, decode_plain
from tests.fixtures.zenoh_helpers import connect_config, listen_config

pytestmark = pytest.mark.timeout(60)
PREFIX = "armhand-line-during-prepare"


async def test_the_line_comes_up_while_the_kernels_load_and_is_told_once_serving(tmp_path, zenoh_endpoint,
                                                                                   monkeypatch):
    release = asyncio.Event()

    def held_loading(**_parts):  # the kernels "load" until the test releases them
        return asyncio.ensure_future(release.wait())

    monkeypatch.setattr(arm_device, "warmup_in_thread", held_loading)
    port = str(tmp_path / "cr1")
    watcher = await Node.open(listen_config(zenoh_endpoint), KeySpace(PREFIX), "watcher")
    seen: list[tuple[str, dict]] = []
    alive = asyncio.Event()
    watcher.subscribe(watcher.keys.arm_state, lambda key, payload: seen.append(("state", decode_plain(payload))))
    watcher.subscribe(watcher.keys.device_key("arm", "event"),
                      lambda key, payload: seen.append(("event", decode_plain(payload))))
    watcher.watch_alive(watcher.keys.alive("arm"), lambda key, present: present and alive.set())
    async with CR1Simulator(link_path=port) as sim:
        node = await Node.open(connect_config(zenoh_endpoint), KeySpace(PREFIX), "arm")
        node.declare_alive_once_serving("arm")
        server = ArmServer(node, port)
        stop = asyncio.Event()
        task = asyncio.create_task(server.run(stop))
        cell = Cell(await Node.open(connect_config(zenoh_endpoint), KeySpace(PREFIX), "client"))
        try:
            async with asyncio.timeout(20):  # the handshake over the 9600-baud line, meanwhile
                while not server.line.connected:
                    await asyncio.sleep(0.02)
            assert sim.lines_received > 0
            await asyncio.sleep(0.3)  # polls run; a published sample would have arrived by now
            assert seen == [] and not alive.is_set()

            release.set()
            async with asyncio.timeout(10):
                while not any(kind == "state" and sample.get("connected") for kind, sample in seen):
                    await asyncio.sleep(0.01)
            assert ("event", "connected") in [(kind, sample.get("kind")) for kind, sample in seen]
            # Seen connected: the command key already answers (a queryable, not just a state).
            assert (await cell.arm.cntl(True))["control"] is True
            await asyncio.wait_for(alive.wait(), 10)
        finally:
            cell.close()
            release.set()  # a server still preparing ends only once its loading does
            stop.set()
            await task
            node.close()
    watcher.close()
