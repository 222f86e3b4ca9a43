"""The arm and hand servers against their simulators on real ptys, where the test can hold
the device's answer to one exchange: the simulator receives nothing from the line that
`hold` matches until `release`, so that exchange stays on the wire while the test queues
what must wait behind it. Every line that reached the pty is kept, in order, in `arrived`.

The servers get a long answer margin, so a held exchange does not time out while the
test sets up what comes next on a loaded machine."""

from __future__ import annotations

import asyncio
import contextlib
import functools
from collections.abc import AsyncIterator, Callable
from dataclasses import dataclass
from pathlib import Path

from armhand.arm.server import ArmServer
from armhand.arm.simulator import CR1Simulator
from armhand.client import Cell
from armhand.hand.calibration_file import default_calibration
from armhand.hand.server import HandServer
from armhand.hand.simulator import Ssc32Simulator
from armhand.runtime import Node
from armhand.runtime.line_arbiter import Lane, LineArbiter
from armhand.schemas import KeySpace
from tests.fixtures.device_cell import serving
from tests.fixtures.zenoh_helpers import listen_config

PREFIX = "armhand-stop-test"
READY_Q = [0.0, 30.0, 100.0, 0.0, 45.0, 0.0]
HELD_ANSWER_MARGIN_S = 10.0


class LineGate:
    """In front of a simulator's input: passes whole lines on, except from the first line
    that the armed predicate matches, which it keeps (with all that follows) until `release`."""

    def __init__(self, forward: Callable[[bytes], None]) -> None:
        self._forward = forward
        self._partial = bytearray()
        self._held = bytearray()
        self._match: Callable[[str], bool] | None = None
        self.holding = asyncio.Event()
        self.arrived: list[str] = []  # every line that reached the device side, in order
        self.held_at: int | None = None  # index in `arrived` of the line held last

    def hold(self, match: Callable[[str], bool]) -> None:
        self._match = match

    def release(self) -> None:
        held, self._held = bytes(self._held), bytearray()
        self.holding.clear()
        for line in held.split(b"\r")[:-1]:
            self._forward(line + b"\r")

    def feed(self, data: bytes) -> None:
        self._partial.extend(data)
        while (end := self._partial.find(b"\r")) >= 0:
            line = bytes(self._partial[: end + 1])
            del self._partial[: end + 1]
            text = line[:-1].decode("latin-1").strip()
            if text:
                self.arrived.append(text)
            if self.holding.is_set():
                self._held.extend(line)
            elif self._match is not None and self._match(text):
                self._match = None
                self.held_at = len(self.arrived) - 1
                self._held.extend(line)
                self.holding.set()
            else:
                self._forward(line)

    def since_held(self) -> list[str]:
        """The lines that arrived after the held one."""
        assert self.held_at is not None, "nothing was held"
        return self.arrived[self.held_at + 1 :]


class GatedCR1(CR1Simulator):
    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.gate = LineGate(functools.partial(CR1Simulator._on_data, self))

    def _on_data(self, data: bytes) -> None:
        self.gate.feed(data)


class GatedSsc32(Ssc32Simulator):
    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.gate = LineGate(functools.partial(Ssc32Simulator._on_data, self))

    def _on_data(self, data: bytes) -> None:
        self.gate.feed(data)


@dataclass
class GatedCell:
    sim: GatedCR1 | GatedSsc32
    server: ArmServer | HandServer
    client: Cell

    @property
    def gate(self) -> LineGate:
        return self.sim.gate

    @property
    def arbiter(self) -> LineArbiter:
        return self.server.link.arbiter

    async def until(self, predicate: Callable[[], bool], what: str, timeout: float = 20.0) -> None:
        """Until `predicate()` holds (the server's own state, checked as the loop turns)."""
        try:
            async with asyncio.timeout(timeout):
                while not predicate():
                    await asyncio.sleep(0.002)
        except TimeoutError:
            raise AssertionError(f"{what}: not reached within {timeout:g} s") from None

    async def waiting(self, lane: Lane, count: int = 1) -> None:
        await self.until(lambda: self.arbiter.waiting(lane) >= count, f"{count} waiting in the {lane} lane")

    async def held(self, match: Callable[[str], bool], what: str) -> None:
        """Hold the next exchange whose line matches, and wait until it is held."""
        self.gate.hold(match)
        await self.until(self.gate.holding.is_set, f"an exchange held ({what})")


async def _first_state(client_device, timeout: float = 20.0) -> None:
    async with asyncio.timeout(timeout):
        while not (await client_device.state(timeout)).get("connected"):
            await asyncio.sleep(0.02)


@contextlib.asynccontextmanager
async def gated_arm(tmp_path: Path, endpoint: str) -> AsyncIterator[GatedCell]:
    port = str(tmp_path / "cr1")
    sim = GatedCR1(link_path=port, initial_q=READY_Q)
    await sim.start()
    node = await Node.open(listen_config(endpoint), KeySpace(PREFIX), "arm")
    server = ArmServer(node, port, answer_margin_s=HELD_ANSWER_MARGIN_S)
    async with serving(sim, node, server, endpoint) as client:
        await _first_state(client.arm)
        await client.arm.cntl(True)  # a reply: the client reaches the server's queryable
        await client.arm.servo(True)
        yield GatedCell(sim, server, client)


@contextlib.asynccontextmanager
async def gated_hand(tmp_path: Path, endpoint: str) -> AsyncIterator[GatedCell]:
    port = str(tmp_path / "ssc32")
    calibration = default_calibration()
    sim = GatedSsc32(link_path=port, initial_pulses=dict.fromkeys(calibration.channels, 1500))
    await sim.start()
    node = await Node.open(listen_config(endpoint), KeySpace(PREFIX), "hand")
    server = HandServer(node, port, calibration)
    server.line.answer_margin_s = HELD_ANSWER_MARGIN_S
    async with serving(sim, node, server, endpoint) as client:
        await _first_state(client.hand)
        await client.hand.limits()  # a reply: the client reaches the server's queryable
        yield GatedCell(sim, server, client)
