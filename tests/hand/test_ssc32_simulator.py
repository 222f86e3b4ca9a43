"""The SSC-32 simulator over a real pseudo-terminal, driven through the same serial code
(`armhand.runtime.serial_link`, pyserial-asyncio) that would open /dev/ttyUSB0.

Timing assertions give lower bounds (the simulator must never be faster than the real
line or the real servos) and only loose upper bounds: machines are noisy.
"""

import asyncio
import contextlib
import os
import time

import pytest

from armhand.hand.simulator import Ssc32Simulator
from armhand.runtime.serial_link import SerialClosed, SerialLink

pytestmark = pytest.mark.timeout(20)


@contextlib.asynccontextmanager
async def connected(**simulator_options):
    async with Ssc32Simulator(**simulator_options) as simulator:
        link = await SerialLink.open(simulator.path, baudrate=simulator.framing.baud)
        try:
            yield simulator, link
        finally:
            await link.close()


async def ask(link, line: bytes, reply_length: int, timeout=2.0) -> bytes:
    link.write(line)
    return await link.read_exactly(reply_length, timeout)


async def qp(link, channel: int) -> int:
    return (await ask(link, b"QP%d\r" % channel, 1))[0] * 10


async def wait_until_idle(link, timeout=5.0) -> float:
    """Poll Q until '.'; returns the time it was first seen."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if await ask(link, b"Q\r", 1) == b".":
            return time.monotonic()
        await asyncio.sleep(0.005)
    raise AssertionError("still moving")


async def test_version():
    async with connected() as (_, link):
        link.write(b"VER\r")
        assert await link.read_until(b"\r", 2) == b"SSC32-V2.50USB\r"


async def test_first_move_jumps():
    async with connected() as (simulator, link):
        assert await qp(link, 15) == 0  # pulse off after power-up
        link.write(b"#15P1800T2000\r")
        assert await qp(link, 15) == 1800
        assert await ask(link, b"Q\r", 1) == b"."
        assert simulator.pulses() == {15: 1800}


async def test_q_while_moving_then_idle():
    async with connected(initial_pulses={15: 1000}) as (simulator, link):
        started = time.monotonic()
        link.write(b"#15P1500T300\r")
        assert await ask(link, b"Q\r", 1) == b"+"
        assert simulator.moving
        finished = await wait_until_idle(link)
        assert finished - started >= 0.3
        assert await qp(link, 15) == 1500
        assert not simulator.moving


async def test_qp_during_a_ramp_is_about_linear():
    async with connected(initial_pulses={15: 1000}) as (_, link):
        link.write(b"#15P2000T1000\r")
        await link.drain()
        started = time.monotonic()
        samples = []
        for _ in range(8):
            await asyncio.sleep(0.1)
            before = time.monotonic()
            pulse = await qp(link, 15)
            samples.append(((before + time.monotonic()) / 2 - started, pulse))
        assert [p for _, p in samples] == sorted(p for _, p in samples)
        for elapsed, pulse in samples:
            expected = 1000 + 1000 * min(elapsed, 1.0)
            # 10 us from the /10 byte, the rest for scheduling noise (50 ms of ramp)
            assert abs(pulse - expected) <= 60, (elapsed, pulse)
        # slope from first to last sample, about 1000 us/s
        (t0, p0), (t1, p1) = samples[0], samples[-1]
        assert (p1 - p0) / (t1 - t0) == pytest.approx(1000, rel=0.2)


@pytest.mark.parametrize("line, expected_s", [
    (b"#15P1600S1000T200\r", 0.6),   # distance / S = 600 / 1000 > T
    (b"#15P1600S5000T500\r", 0.5),   # T > distance / S = 0.12
    (b"#15P1600#14P1300S500T100\r", 0.6),  # group: the slowest servo (300 / 500) sets it
])
async def test_duration_is_max_of_time_and_distance_over_speed(line, expected_s):
    async with connected(initial_pulses={15: 1000, 14: 1000}) as (simulator, link):
        started = time.monotonic()
        link.write(line)
        finished = await wait_until_idle(link)
        assert simulator.model.last_move_duration_s == pytest.approx(expected_s)
        assert finished - started >= expected_s
        assert finished - started < expected_s * 1.5 + 0.5
        assert await qp(link, 15) == 1600


async def test_group_servos_start_and_end_together():
    async with connected(initial_pulses={15: 1000, 14: 2000}) as (simulator, link):
        link.write(b"#15P2000#14P1500T400\r")
        await asyncio.sleep(0.2)
        reply = await ask(link, b"QP15QP14\r", 2)
        p15, p14 = reply[0] * 10, reply[1] * 10
        # same fraction of their way (1000 and 500 us to go)
        assert (p15 - 1000) / 1000 == pytest.approx((2000 - p14) / 500, abs=0.05)
        await wait_until_idle(link)
        assert simulator.pulses() == {14: 1500, 15: 2000}


async def test_firmware_clamping_and_pulse_off():
    async with connected() as (simulator, link):
        link.write(b"#1P100#2P2900#3P1500T0\r")
        assert await ask(link, b"QP1QP2QP3\r", 3) == bytes([50, 250, 150])
        link.write(b"#3P0\r")
        assert await ask(link, b"QP3\r", 1) == bytes([0])
        assert simulator.pulses() == {1: 500, 2: 2500}


async def test_stop_halts_one_servo_mid_move():
    async with connected(initial_pulses={15: 1000, 14: 1000}) as (simulator, link):
        link.write(b"#15P2000#14P2000T600\r")
        await asyncio.sleep(0.2)
        link.write(b"STOP 15\r")
        stopped_at = await qp(link, 15)
        assert 1100 <= stopped_at <= 1700
        await wait_until_idle(link)  # channel 14 finishes its move
        assert await qp(link, 15) == stopped_at
        assert await qp(link, 14) == 2000
        assert abs(simulator.pulse(15) - stopped_at) <= 5


async def test_new_move_during_a_move_starts_where_the_servo_is():
    async with connected(initial_pulses={15: 1000}) as (_, link):
        link.write(b"#15P2000T400\r")
        await asyncio.sleep(0.2)
        link.write(b"#15P1000T400\r")
        turned_at = await qp(link, 15)
        assert 1300 <= turned_at <= 1700  # did not jump to 2000 first
        await asyncio.sleep(0.1)
        assert await qp(link, 15) < turned_at


async def test_garbage_is_ignored_silently():
    async with connected() as (simulator, link):
        garbage = [b"hello\r", b"#99P1500\r", b"#15P\r", b"\xff\x00\r", b"QP40\r", b"#15P1500X\r"]
        for line in garbage:
            link.write(line)
        await asyncio.sleep(0.05)
        assert link.in_waiting == 0  # no error reply, as the real board
        assert simulator.pulses() == {}
        link.write(b"ver\r")  # and it still understands what follows
        assert await link.read_until(b"\r", 2) == b"SSC32-V2.50USB\r"
        assert simulator.ignored_lines == [line[:-1] for line in garbage]


async def test_case_and_spaces():
    async with connected() as (_, link):
        link.write(b"# 15 p 1200 t 0\r")
        assert await ask(link, b"qp 15 qp 16\r", 2) == bytes([120, 0])


async def test_replies_are_paced_at_the_baud_rate():
    async with connected(baud=9600) as (_, link):
        started = time.monotonic()
        link.write(b"VER\r")
        reply = await link.read_until(b"\r", 2)
        # 15 bytes at 9600 8N1 = 960 characters/s (plus the 4 command bytes)
        assert time.monotonic() - started >= len(reply) / 960
        channels = b"".join(b"QP%d" % channel for channel in range(16))
        started = time.monotonic()
        link.write(channels + b"\r")
        await link.read_exactly(16, 2)
        assert time.monotonic() - started >= (16 + len(channels) + 1) / 960


async def test_link_symlink_is_made_and_removed(tmp_path):
    link_path = tmp_path / "ssc32"

    async with Ssc32Simulator(link_path=link_path) as simulator:
        assert os.readlink(link_path) == simulator.path
        async with await SerialLink.open(str(link_path), baudrate=115200) as link:
            link.write(b"VER\r")
            assert await link.read_until(b"\r", 2) == b"SSC32-V2.50USB\r"
    assert not link_path.exists() and not link_path.is_symlink()


async def test_stopping_the_simulator_is_an_unplug_and_it_can_come_back(tmp_path):
    link_path = tmp_path / "ssc32"

    simulator = Ssc32Simulator(link_path=link_path)
    await simulator.start()
    link = await SerialLink.open(str(link_path), baudrate=115200)
    await simulator.stop()
    with pytest.raises(SerialClosed):
        link.write(b"Q\r")
        await link.read_exactly(1, 2)
    await link.close()
    await simulator.start()  # "plugged in again" at the same name
    async with await SerialLink.open(str(link_path), baudrate=115200) as link:
        assert await ask(link, b"Q\r", 1) == b"."
    await simulator.stop()


async def test_run_serves_until_cancelled():
    simulator = Ssc32Simulator()
    task = asyncio.create_task(simulator.run())
    while not simulator.is_running:
        await asyncio.sleep(0.01)
    async with await SerialLink.open(simulator.path) as link:
        assert await ask(link, b"Q\r", 1) == b"."
    task.cancel()
    with contextlib.suppress(asyncio.CancelledError):
        await task
    assert not simulator.is_running
