"""`armhand.runtime.serial_link` behaviour the hand driver relies on, over a real pty."""

import asyncio

import pytest

from armhand.hand.simulator import Ssc32Simulator
from armhand.runtime.serial_link import LineFraming, SerialClosed, SerialLink, SerialTimeout

pytestmark = pytest.mark.timeout(20)


def test_framing_bits_per_character():
    assert LineFraming(115200).bits_per_char == 10
    cr1 = LineFraming.parse(9600, "8E2")
    assert (cr1.data_bits, cr1.parity, cr1.stop_bits, cr1.bits_per_char) == (8, "E", 2, 12)
    assert cr1.char_time_s == pytest.approx(1 / 800)
    assert LineFraming(115200).wire_time_s(176) == pytest.approx(176 * 10 / 115200)
    with pytest.raises(ValueError):
        LineFraming(9600, parity="X")


async def test_timeout_keeps_partial_reply_and_discard_resynchronises():
    async with Ssc32Simulator() as simulator, await SerialLink.open(simulator.path, baudrate=115200) as link:
        link.write(b"VER\r")
        with pytest.raises(SerialTimeout):
            await link.read_exactly(100, 0.1)  # asks too much: times out...
        assert link.in_waiting == 15            # ...but keeps what came
        assert await link.read_until(b"\r", 1) == b"SSC32-V2.50USB\r"
        link.write(b"Q\rQ\r")
        await asyncio.sleep(0.05)
        assert link.discard_input() == b".."
        with pytest.raises(SerialTimeout):
            await link.read_until(b"\r", 0.05)


async def test_opening_a_missing_port_is_serial_closed(tmp_path):
    with pytest.raises(SerialClosed):
        await SerialLink.open(str(tmp_path / "nothing"), baudrate=115200)


async def test_closed_link_refuses_io():
    async with Ssc32Simulator() as simulator:
        link = await SerialLink.open(simulator.path, baudrate=115200)
        await link.close()
        assert not link.is_open
        with pytest.raises(SerialClosed):
            link.write(b"Q\r")
        with pytest.raises(SerialClosed):
            await link.read_exactly(1, 0.1)


async def test_cr1_framing_opens_a_pty():
    # The arm's 9600 8E2 goes through the same call; a pty accepts it (and drops parity).
    async with (
        Ssc32Simulator(baud=9600) as simulator,
        await SerialLink.open(simulator.path, LineFraming.parse(9600, "8E2")) as link,
    ):
        link.write(b"VER\r")
        assert await link.read_until(b"\r", 2) == b"SSC32-V2.50USB\r"
