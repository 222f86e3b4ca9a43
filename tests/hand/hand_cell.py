"""The hand server against the SSC-32 simulator over a real pty, with a client, in one loop."""

from __future__ import annotations

import asyncio
import contextlib
from collections.abc import AsyncIterator
from dataclasses import dataclass
from pathlib import Path

from zenoh_helpers import listen_config

from armhand.client import Cell
from armhand.hand.calibration_file import default_calibration
from armhand.hand.server import HandServer
from armhand.hand.simulator import Ssc32Simulator
from armhand.runtime import Node
from armhand.schemas import KeySpace

PREFIX = "armhand-test"


@dataclass
class HandCell:
    sim: Ssc32Simulator
    server: HandServer
    client: Cell
    port: str

    def move_lines(self) -> list[bytes]:
        """Lines with a servo move that reached the simulator (polls excluded)."""
        return [line.raw for line in self.sim.received_lines if line.raw.lstrip().startswith(b"#")]

    async def wait_connected(self, timeout: float = 10.0) -> None:
        async with asyncio.timeout(timeout):
            while not self.server.link.connected:
                await asyncio.sleep(0.02)


@contextlib.asynccontextmanager
async def hand_cell(tmp_path: Path, endpoint: str, *, initial_pulse: int | None = 1500, baud: int = 115200) -> AsyncIterator[HandCell]:
    port = str(tmp_path / "ssc32")
    calibration = default_calibration()
    initial = {ch: initial_pulse for ch in calibration.channels} if initial_pulse else None
    sim = Ssc32Simulator(baud=baud, link_path=port, initial_pulses=initial)
    await sim.start()
    node = await Node.open(listen_config(endpoint), KeySpace(PREFIX), "hand")
    server = HandServer(node, port, calibration, baud=baud)
    stop = asyncio.Event()
    task = asyncio.create_task(server.run(stop))
    client = await Cell.open(prefix=PREFIX, connect=[endpoint], multicast_scouting=False)
    cell = HandCell(sim, server, client, port)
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
