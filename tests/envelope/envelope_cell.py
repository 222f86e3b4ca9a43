"""The arm server, the hand server and the coordinator in one loop on one Zenoh session,
against the CR1 and SSC-32 simulators on real ptys, with a client on its own session: the
parts that check the cell's envelope, given the envelope under test."""

from __future__ import annotations

import asyncio
import contextlib
from collections.abc import AsyncIterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from armhand.arm.server import ArmServer
from armhand.arm.server.envelope_guard import use_envelope
from armhand.client import Cell
from armhand.coordinator.cell_config import load_cell_config
from armhand.coordinator.service import Coordinator
from armhand.hand.calibration_file import default_calibration
from armhand.hand.server import HandServer
from armhand.hand.simulator import Ssc32Simulator
from armhand.kinematics import Talos, matrix_to_xyzabc
from armhand.kinematics.envelope import Envelope
from armhand.runtime import Node
from armhand.schemas import KeySpace
from armhand.tools.bench.arm_simulator import TimedCR1Simulator
from tests.fixtures.arm_cell import POLL_WORDS, READY_Q
from tests.fixtures.zenoh_helpers import listen_config

PREFIX = "armhand-envelope-test"
CELL = load_cell_config()
# The palm frame as the arm's TOOL: targets are palm poses in the world.
HANDHUB = matrix_to_xyzabc(Talos().handhub).tolist()


@dataclass
class EnvelopeCell:
    cr1: TimedCR1Simulator
    ssc32: Ssc32Simulator
    arm_server: ArmServer
    hand_server: HandServer
    client: Cell

    def mark(self) -> tuple[int, int]:
        """Where the CR1 simulator's received lines and motions are now."""
        return len(self.cr1.received), len(self.cr1.controller.motions)

    def sent_since(self, mark: tuple[int, int]) -> tuple[list[str], int]:
        """Command lines (not the server's polls) and motions the controller got since `mark`."""
        lines = [line.text for line in list(self.cr1.received)[mark[0]:]
                 if not line.text.split(";", 2)[-1].startswith(POLL_WORDS)]
        return lines, len(self.cr1.controller.motions) - mark[1]

    async def wait_hand_known(self, J: np.ndarray, timeout: float = 10.0) -> None:
        """Until the arm server's view of the hand is `J`, standing still."""
        view = self.arm_server.ops.envelope.hand
        async with asyncio.timeout(timeout):
            while True:
                state = view.state()
                if state is not None and not state.moving and np.allclose(state.q, J, atol=0.5):
                    postures, _ = view.postures(self.arm_server.ops.envelope.envelope.bodies)
                    if len(postures) == 1:
                        return
                await asyncio.sleep(0.02)

    async def ready(self, hand: np.ndarray) -> None:
        """CNTL and servo on, TOOL = the palm, the arm at READY_Q, the hand at `hand` (and the
        arm server knowing it)."""
        arm = self.client.arm
        await arm.cntl(True)
        await arm.servo(True)
        await arm.tool(HANDHUB)
        await arm.mvj(READY_Q)
        await arm.wait_stop(timeout_s=20)
        await self.client.hand.move(hand.tolist(), ms=200)
        await self.client.hand.wait_stop(timeout_s=10)
        await self.wait_hand_known(hand)


@contextlib.asynccontextmanager
async def envelope_cell(tmp_path: Path, endpoint: str, envelope: Envelope | None = None) -> AsyncIterator[EnvelopeCell]:
    calibration = default_calibration()
    cr1 = TimedCR1Simulator(link_path=str(tmp_path / "cr1"))
    # Every servo holding a pulse, as after an earlier session: positions are known.
    ssc32 = Ssc32Simulator(link_path=str(tmp_path / "ssc32"), initial_pulses=dict.fromkeys(calibration.channels, 1500))
    await cr1.start()
    await ssc32.start()
    node = await Node.open(listen_config(endpoint), KeySpace(PREFIX), "envelope-cell")
    arm_server = ArmServer(node, str(tmp_path / "cr1"), move_gap_s=0.1)
    use_envelope(arm_server, envelope)
    hand_server = HandServer(node, str(tmp_path / "ssc32"), calibration)
    coordinator = Coordinator(node, CELL, envelope=envelope)
    stop = asyncio.Event()
    tasks = [asyncio.create_task(part.run(stop)) for part in (arm_server, hand_server, coordinator)]
    client: Cell | None = None
    try:
        for service in ("arm", "hand", "coord"):
            node.declare_alive(service)
        client = await Cell.open(prefix=PREFIX, connect=[endpoint], multicast_scouting=False)
        async with asyncio.timeout(30):
            for device in (client.arm, client.hand):
                while not (await device.state(5.0)).get("connected"):
                    await asyncio.sleep(0.05)
        yield EnvelopeCell(cr1, ssc32, arm_server, hand_server, client)
    finally:
        if client is not None:
            client.close()
        stop.set()
        await asyncio.gather(*tasks, return_exceptions=True)
        node.close()
        await ssc32.stop()
        await cr1.stop()
