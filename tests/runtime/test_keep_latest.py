"""`Node.keep_latest`: the newest sample of a stream, kept by Zenoh's thread, over two real
sessions on loopback."""

from __future__ import annotations

import asyncio
import time

import pytest

from armhand.runtime import Node
from armhand.schemas import KeySpace
from tests.fixtures.zenoh_helpers import connect_config, listen_config

pytestmark = pytest.mark.timeout(30)


async def test_keeps_the_newest_sample_and_counts_them(zenoh_endpoint):
    keys = KeySpace("armhand-test-latest")
    publisher_node = await Node.open(listen_config(zenoh_endpoint), keys, "publisher")
    reader = await Node.open(connect_config(zenoh_endpoint), keys, "reader")
    try:
        key = keys.hand_state
        latest = reader.keep_latest(key)
        assert latest.latest is None
        publisher = publisher_node.session.declare_publisher(key)
        # The sessions find each other in their own time: publish until the reader has one
        # (those before the route exists are lost; the rest arrive in order).
        puts = 0
        async with asyncio.timeout(10):
            while latest.latest is None:
                puts += 1
                publisher.put(f"first {puts}".encode())
                await asyncio.sleep(0.05)
        seen = latest.latest
        still_coming = puts - int(seen.payload.split()[1])  # sent after the one seen
        before = time.monotonic()
        for n in range(5):
            publisher.put(f"state {n}".encode())
        async with asyncio.timeout(10):
            while latest.latest.payload != b"state 4":
                await asyncio.sleep(0.01)
        newest = latest.latest
        assert newest.count == seen.count + still_coming + 5  # every sample counted, the newest kept
        assert newest.received_at >= before
    finally:
        reader.close()
        publisher_node.close()
