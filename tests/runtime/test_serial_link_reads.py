"""`armhand.runtime.serial_link` reads over a real pty: a reader wakes when what it waits
for is there, not once per byte, and its deadline and cancellation behave."""

from __future__ import annotations

import asyncio
import os
import tty
from collections.abc import AsyncIterator, Coroutine
from contextlib import asynccontextmanager
from typing import Any

import pytest

from armhand.runtime.pty_link import PtyLink
from armhand.runtime.serial_link import LineFraming, SerialLink, SerialTimeout

pytestmark = pytest.mark.timeout(20)

LINE = LineFraming(115200)


@asynccontextmanager
async def pty_pair() -> AsyncIterator[tuple[int, SerialLink]]:
    """(master fd written by the test, SerialLink on the slave)."""
    master, slave = os.openpty()
    tty.setraw(slave)
    try:
        link = await SerialLink.open(os.ttyname(slave), LINE)
        try:
            yield master, link
        finally:
            await link.close()
    finally:
        os.close(master)
        os.close(slave)


async def resumptions(coroutine: Coroutine[Any, Any, Any]) -> tuple[Any, int]:
    """Drive `coroutine` by hand: its result and how many times it waited on a future
    (each wait is one wake-up of the reader by the event loop)."""
    waits = 0
    while True:
        try:
            future = coroutine.send(None)
        except StopIteration as done:
            return done.value, waits
        waits += 1
        if future is None:  # a bare yield (sleep(0)): one loop turn
            await asyncio.sleep(0)
        else:
            await asyncio.shield(future)


async def trickle(master: int, data: bytes) -> None:
    """One byte per loop turn, each its own arrival on the slave (as a 9600 line hands them over)."""
    for byte in data:
        os.write(master, bytes([byte]))
        await asyncio.sleep(0.002)


async def test_a_reply_arriving_byte_by_byte_wakes_the_reader_once():
    async with pty_pair() as (master, link):
        feeding = asyncio.ensure_future(trickle(master, b"QoKA1060;1;0\rnext"))
        reply, waits = await resumptions(link.read_until(b"\r", timeout=5))
        await feeding
        assert reply == b"QoKA1060;1;0\r"
        assert waits == 1
        assert await link.read_exactly(4, timeout=1) == b"next"


async def test_read_exactly_waits_for_the_count_in_one_wake_up():
    async with pty_pair() as (master, link):
        feeding = asyncio.ensure_future(trickle(master, b"abcdefgh"))
        data, waits = await resumptions(link.read_exactly(8, timeout=5))
        await feeding
        assert (data, waits) == (b"abcdefgh", 1)


async def test_a_deadline_raises_and_keeps_the_partial_reply():
    async with pty_pair() as (master, link):
        os.write(master, b"QoK")
        loop = asyncio.get_running_loop()
        started = loop.time()
        with pytest.raises(SerialTimeout):
            await link.read_until(b"\r", timeout=0.05)
        assert loop.time() - started >= 0.05
        assert link.in_waiting == 3
        os.write(master, b"\r")
        assert await link.read_until(b"\r", timeout=1) == b"QoK\r"


async def test_a_cancelled_read_leaves_the_link_readable():
    async with pty_pair() as (master, link):
        reading = asyncio.ensure_future(link.read_until(b"\r", timeout=0.2))
        await asyncio.sleep(0.01)
        reading.cancel()
        with pytest.raises(asyncio.CancelledError):
            await reading
        await asyncio.sleep(0.3)  # past the cancelled read's deadline: its timer must be gone
        os.write(master, b"QoK\r")
        assert await link.read_until(b"\r", timeout=1) == b"QoK\r"


async def test_a_write_goes_out_while_a_read_is_pending():
    async with pty_pair() as (master, link):
        reading = asyncio.ensure_future(link.read_until(b"\r", timeout=5))
        await asyncio.sleep(0.01)
        link.write(b"STOP\r")
        await link.drain()
        loop = asyncio.get_running_loop()
        got = loop.create_future()
        loop.add_reader(master, lambda: got.done() or got.set_result(os.read(master, 100)))
        try:
            async with asyncio.timeout(2):
                assert await got == b"STOP\r"
        finally:
            loop.remove_reader(master)
        assert not reading.done()
        os.write(master, b"QoK\r")
        assert await reading == b"QoK\r"


async def test_wait_closed_returns_when_the_device_goes_away():
    async with PtyLink(LINE, lambda data: None) as device:
        link = await SerialLink.open(device.path, LINE)
        watching = asyncio.ensure_future(link.wait_closed())
        await asyncio.sleep(0.05)
        assert not watching.done()  # open: still waiting
    # The pty is gone (as when the cable is pulled): the watcher learns it without polling.
    async with asyncio.timeout(5):
        await watching
    assert not link.is_open
    await link.close()


async def test_wait_closed_returns_when_closed_here():
    async with pty_pair() as (_master, link):
        watching = asyncio.ensure_future(link.wait_closed())
        await link.close()
        async with asyncio.timeout(5):
            await watching
