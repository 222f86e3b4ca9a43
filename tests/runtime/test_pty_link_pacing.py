"""`armhand.runtime.pty_link`: a simulator's pty keeps the real line's timing both ways.

An answer leaves in one burst when its last character is due, so the driver wakes once per
answer; what must hold is that no byte reaches the other side earlier than a real line
at that baud rate and framing would deliver it. The bounds here allow lateness only.
"""

from __future__ import annotations

import asyncio
import os

import pytest

from armhand.runtime.pty_link import PtyLink
from armhand.runtime.serial_link import LineFraming, SerialLink

pytestmark = pytest.mark.timeout(20)

CR1_LINE = LineFraming.parse(9600, "8E2")  # 1.25 ms a character
# Float rounding of loop clock sums, not timing slack: a millionth of a character time.
_ROUNDING_S = 1e-9


class RawReader:
    """The slave side read with plain os.read: every read and the loop time it happened."""

    def __init__(self, path: str) -> None:
        self.fd = os.open(path, os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK)
        self.loop = asyncio.get_running_loop()
        self.reads: list[tuple[float, bytes]] = []
        self.changed = asyncio.Event()
        self.loop.add_reader(self.fd, self._ready)

    def _ready(self) -> None:
        self.reads.append((self.loop.time(), os.read(self.fd, 4096)))
        self.changed.set()

    async def wait_bytes(self, n: int) -> None:
        async with asyncio.timeout(5):
            while sum(len(data) for _, data in self.reads) < n:
                self.changed.clear()
                await self.changed.wait()

    def byte_arrivals(self) -> list[float]:
        return [at for at, data in self.reads for _ in data]

    def close(self) -> None:
        self.loop.remove_reader(self.fd)
        os.close(self.fd)


async def test_no_output_byte_arrives_before_a_real_line_would_deliver_it():
    async with PtyLink(CR1_LINE, lambda data: None) as link:
        reader = RawReader(link.path)
        try:
            loop = asyncio.get_running_loop()
            first, second = b"QoKA1060;1;0\r", b"J1;0.00;J2;30.00;J3;100.00\r"
            written_at = loop.time()
            link.write(first)
            link.write(second)  # queued while the first is on the wire: follows it back to back
            await reader.wait_bytes(len(first) + len(second))
        finally:
            reader.close()
    arrivals = reader.byte_arrivals()
    assert b"".join(data for _, data in reader.reads) == first + second
    for k, arrived in enumerate(arrivals):
        # Byte k's last bit leaves k + 1 character times after the line started sending.
        assert arrived >= written_at + (k + 1) * CR1_LINE.char_time_s - _ROUNDING_S, (k, arrived - written_at)
    assert arrivals[-1] - written_at < 2.0  # a hang guard, not a speed claim


async def test_an_answer_written_at_once_reaches_the_reader_in_one_read():
    async with PtyLink(CR1_LINE, lambda data: None) as link:
        reader = RawReader(link.path)
        try:
            answer = b"QoKJ1;10.90;J2;30.00;J3;100.00;J4;0.00;J5;45.00;J6;0.00;;****,****;100;0.00;00000000\r"
            link.write(answer)
            await reader.wait_bytes(len(answer))
        finally:
            reader.close()
    # One wake-up of the driver per answer, not one per character.
    assert [data for _, data in reader.reads] == [answer]


async def test_input_reaches_the_simulator_no_earlier_than_its_wire_time():
    received: list[tuple[float, bytes]] = []
    got = asyncio.Event()
    loop = asyncio.get_running_loop()

    def on_data(data: bytes) -> None:
        received.append((loop.time(), data))
        got.set()

    async with PtyLink(CR1_LINE, on_data) as link, await SerialLink.open(link.path, CR1_LINE) as driver:
        request = b"1;1;EXECJ1=(30.000,30.000,100.000,0.000,45.000,0.000)\r"
        sent_at = loop.time()
        driver.write(request)
        async with asyncio.timeout(5):
            while sum(len(data) for _, data in received) < len(request):
                got.clear()
                await got.wait()
    assert b"".join(data for _, data in received) == request
    delivered = 0
    for at, data in received:
        delivered += len(data)
        assert at >= sent_at + delivered * CR1_LINE.char_time_s - _ROUNDING_S, (delivered, at - sent_at)


async def test_the_slow_fault_stretches_every_byte():
    async with PtyLink(CR1_LINE, lambda data: None) as link:
        reader = RawReader(link.path)
        try:
            link.set_output_slowdown(10.0)
            loop = asyncio.get_running_loop()
            answer = b"QoK\r"
            written_at = loop.time()
            link.write(answer)
            await reader.wait_bytes(len(answer))
        finally:
            reader.close()
    for k, arrived in enumerate(reader.byte_arrivals()):
        assert arrived >= written_at + (k + 1) * 10 * CR1_LINE.char_time_s - _ROUNDING_S
