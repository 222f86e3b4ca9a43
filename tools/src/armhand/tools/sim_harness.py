"""A cell for benchmarks and tests: both simulators in THIS process (so their motion
records share one clock), the arm, hand and coordinator services as real processes, one
router, and a client.

    async with SimulatedCellHarness() as cell:
        await cell.client.coord.run(sequence=...)
"""

from __future__ import annotations

import asyncio
from pathlib import Path

from armhand.arm.simulator.cr1_simulator import CR1Simulator
from armhand.cell.supervisor import Supervisor
from armhand.client.cell import Cell
from armhand.client.connection import open_node
from armhand.hand.calibration_file import default_calibration
from armhand.hand.simulator import Ssc32Model, Ssc32Simulator


class SimulatedCellHarness:
    def __init__(self, prefix: str = "armhand-harness", services: tuple[str, ...] = ("arm", "hand", "coord")) -> None:
        self.supervisor = Supervisor(prefix, log_level="warning")
        self.services = services
        workdir = self.supervisor.workdir
        self.cr1 = CR1Simulator(link_path=str(workdir / "cr1"))
        self.ssc32 = Ssc32Simulator(link_path=str(workdir / "ssc32"))
        self.client: Cell | None = None

    @property
    def ports(self) -> dict[str, Path]:
        return {"arm": self.supervisor.workdir / "cr1", "hand": self.supervisor.workdir / "ssc32"}

    async def __aenter__(self) -> SimulatedCellHarness:
        try:
            await self.cr1.start()
            await self.ssc32.start()
            await self.supervisor.start_router()
            spawns = []
            for service in self.services:
                port = self.ports.get(service)
                spawns.append(self.supervisor.spawn(service, "serve", service,
                                                    *(["--port", str(port)] if port else [])))
            await asyncio.gather(*spawns)
            await self.supervisor.wait_alive(list(self.services))
            self.client = Cell(await open_node(prefix=self.supervisor.prefix, connect=[self.supervisor.endpoint],
                                               multicast_scouting=False, mode="client", name="harness"))
            await self.wait_connected()
        except BaseException:
            # `async with` does not exit what failed to enter: services already spawned would
            # outlive the caller (and keep polling their ptys).
            await self.__aexit__()
            raise
        return self

    async def wait_connected(self, timeout: float = 30.0) -> None:
        async with asyncio.timeout(timeout):
            for device in ("arm", "hand"):
                if device in self.services:
                    client = getattr(self.client, device)
                    while not (await client.state(timeout)).get("connected"):
                        await asyncio.sleep(0.05)

    async def __aexit__(self, *exc: object) -> None:
        if self.client is not None:
            self.client.close()
        await self.supervisor.stop()
        await self.ssc32.stop()
        await self.cr1.stop()

    def power_cycle_hand(self) -> None:
        """The SSC-32 board loses its power and comes back under a live USB link: every
        servo's pulse off, no position known (the hand server sees it at its next poll)."""
        self.ssc32.model = Ssc32Model(default_calibration().own_speed_us_per_s(), version=self.ssc32.model.version)

    def arm_motions(self) -> list[tuple[float, float]]:
        """(start, end) on the loop clock of each arm motion the controller ran."""
        out = []
        for record in self.cr1.controller.motions:
            start = self.cr1.loop_time_of(record.started_at)
            end = (
                self.cr1.loop_time_of(record.ended_at)
                if record.ended_at is not None
                else start + record.planned_duration
            )
            out.append((start, end))
        return out

    def hand_moves(self) -> list[tuple[float, float]]:
        return [(start, start + duration) for start, duration in self.ssc32.model.move_history]
