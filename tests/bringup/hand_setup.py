"""The hand as a lab meets it before calibration: an SSC-32 just powered up (no servo has a
known position) whose servos follow a hidden calibration, and the hand server running the
packaged one; the calibration tool is told neither."""

from __future__ import annotations

import asyncio
import contextlib
from collections.abc import AsyncIterator
from importlib import resources
from pathlib import Path

from armhand.client import Cell
from armhand.hand.calibrate.calibration_writer import Calibrated, calibrated_text
from armhand.hand.calibrate.marks import ServoLine
from armhand.hand.calibration import HandCalibration
from armhand.hand.calibration_file import DEFAULT_CALIBRATION_RESOURCE, default_calibration, load_calibration
from armhand.hand.server import HandServer
from armhand.hand.simulator import Ssc32Simulator
from armhand.hand.simulator.parser import SimGroupMove, Ssc32LineReader
from armhand.runtime import Node
from armhand.schemas import KeySpace
from tests.fixtures.device_cell import serving
from tests.fixtures.zenoh_helpers import cli_flags, listen_config

PREFIX = "armhand-bringup-hand"
# How the hidden hand differs from the packaged calibration, joint by joint (finger, joint
# order): the pulse at 0 deg moved by this many us, the slope scaled by this factor.
HIDDEN_SHIFT_US = (40, -35, 25, -30, 45, -20, 30, -40, 35, -25, 20, -45, 30, -30, 25, -35)
HIDDEN_SLOPE = (1.04, 0.96, 1.03, 0.97, 1.05, 0.95, 1.02, 0.98, 1.04, 0.96, 1.03, 0.97, 1.05, 0.95, 1.02, 0.98)


def packaged_text() -> str:
    return resources.files("armhand.hand").joinpath(DEFAULT_CALIBRATION_RESOURCE).read_text(encoding="utf-8")


def write_hidden_calibration(path: Path) -> HandCalibration:
    lines = {}
    for n, joint in enumerate(default_calibration().joints):
        a = joint.pulse_at_0_us + HIDDEN_SHIFT_US[n]
        b = a + (joint.pulse_at_90_us - joint.pulse_at_0_us) * HIDDEN_SLOPE[n]
        lines[joint.id] = Calibrated(ServoLine(a, round(b), 0.0), "the hidden hand of the test")
    text, _ = calibrated_text(packaged_text(), lines, stamp="test")
    path.write_text(text)
    return load_calibration(path)


def tool_flags(endpoint: str) -> list[str]:
    return ["--prefix", PREFIX, *cli_flags(endpoint)]


class MoveRecorder:
    """Every servo move that reaches the simulated board, from its pty's raw input (the
    simulator's own history keeps only the latest lines, most of them polls)."""

    def __init__(self, sim: Ssc32Simulator) -> None:
        self._reader = Ssc32LineReader()
        self.moves: list[SimGroupMove] = []
        sim.pty.input_tap = self._arrived

    def _arrived(self, data: bytes, _at: float) -> None:
        self.moves.extend(line.command for line in self._reader.feed(data) if isinstance(line.command, SimGroupMove))

    def first_moves(self) -> dict[int, int | None]:
        """Channel -> the time (T, ms) of the first move that named it."""
        first: dict[int, int | None] = {}
        for move in self.moves:
            for servo in move.servos:
                first.setdefault(servo.channel, move.time_ms)
        return first


@contextlib.asynccontextmanager
async def powered_up_hand(tmp_path: Path, endpoint: str, hidden: HandCalibration
                          ) -> AsyncIterator[tuple[Ssc32Simulator, MoveRecorder, Cell]]:
    port = str(tmp_path / "ssc32")
    sim = Ssc32Simulator(link_path=port, own_speed_us_per_s=hidden.own_speed_us_per_s())
    recorder = MoveRecorder(sim)
    await sim.start()
    node = await Node.open(listen_config(endpoint), KeySpace(PREFIX), "hand")
    server = HandServer(node, port, default_calibration())
    async with serving(sim, node, server, endpoint) as client:
        async with asyncio.timeout(10):
            while not server.link.connected:
                await asyncio.sleep(0.02)
        yield sim, recorder, client
