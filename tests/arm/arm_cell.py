"""The arm server against the CR1 simulator over a real pty, with a client, in one event loop."""

from __future__ import annotations

import asyncio
import contextlib
from collections.abc import AsyncIterator
from dataclasses import dataclass, field
from pathlib import Path

from zenoh_helpers import listen_config

from armhand.arm.server import ArmServer
from armhand.client import Cell
from armhand.runtime import Node
from armhand.schemas import KeySpace, decode_plain
from armhand.tools.bench.arm_simulator import TimedCR1Simulator

PREFIX = "armhand-arm-test"
READY_Q = [0.0, 30.0, 100.0, 0.0, 45.0, 0.0]  # off the wrist singularity of the simulator's start
# What the server asks on its own: everything else on the line came from a command.
POLL_WORDS = ("DSTATE", "JPOSF", "PPOSF", "ERROR")


@dataclass
class ArmCell:
    sim: TimedCR1Simulator
    server: ArmServer
    client: Cell
    port: str
    endpoint: str
    events: list[dict] = field(default_factory=list)

    @property
    def arm(self):
        return self.client.arm

    def mark(self) -> int:
        """A position in the simulator's received lines, for `command_lines_since`."""
        return len(self.sim.received)

    def command_lines_since(self, mark: int) -> list[str]:
        """Lines other than the server's own polls that reached the controller since `mark`."""
        lines = list(self.sim.received)[mark:]
        return [line.text for line in lines if not line.text.split(";", 2)[-1].startswith(POLL_WORDS)]

    def events_of(self, kind: str) -> list[dict]:
        return [e for e in self.events if e["kind"] == kind]

    async def wait_connected(self, timeout: float = 15.0) -> None:
        async with asyncio.timeout(timeout):
            while not self.server.line.connected:
                await asyncio.sleep(0.02)

    async def wait_event(self, kind: str, timeout: float = 10.0, after: int = 0) -> dict:
        async with asyncio.timeout(timeout):
            while True:
                for event in self.events[after:]:
                    if event["kind"] == kind:
                        return event
                await asyncio.sleep(0.01)

    async def ready(self, *, ovrd: int = 100, jovrd: int = 100) -> None:
        """CNTL on, servo on, speeds, and off the start singularity."""
        await self.arm.cntl(True)
        await self.arm.servo(True)
        await self.arm.ovrd(ovrd)
        await self.arm.jovrd(jovrd)
        await self.arm.mvj(READY_Q)
        await self.arm.wait_stop(timeout_s=10)


@contextlib.asynccontextmanager
async def arm_cell(tmp_path: Path, endpoint: str, *, speed_factor: float = 1.0, initial_q=None,
                   move_gap_s: float = 0.1) -> AsyncIterator[ArmCell]:
    port = str(tmp_path / "cr1")
    options = {} if initial_q is None else {"initial_q": initial_q}
    sim = TimedCR1Simulator(link_path=port, speed_factor=speed_factor, **options)
    await sim.start()
    node = await Node.open(listen_config(endpoint), KeySpace(PREFIX), "arm")
    node.declare_alive("arm")
    server = ArmServer(node, port, move_gap_s=move_gap_s)
    stop = asyncio.Event()
    task = asyncio.create_task(server.run(stop))
    client = await Cell.open(prefix=PREFIX, connect=[endpoint], multicast_scouting=False)
    cell = ArmCell(sim, server, client, port, endpoint)
    client.node.subscribe(client.node.keys.arm_event, lambda _k, payload: cell.events.append(decode_plain(payload)))
    try:
        await cell.wait_connected()
        await asyncio.sleep(0.3)  # the client session finds the server's queryable
        yield cell
    finally:
        client.close()
        stop.set()
        await task
        node.close()
        await sim.stop()

