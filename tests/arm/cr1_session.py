"""The CR1 simulator on a real pty, driven through the serial transport the arm server uses."""

from __future__ import annotations

import asyncio
import contextlib
from collections.abc import AsyncIterator

from armhand.arm.simulator import CR1Simulator
from armhand.runtime.serial_link import LineFraming, SerialLink

CR1_LINE = LineFraming.parse(9600, "8E2")
READY_Q = (0.0, 30.0, 100.0, 0.0, 45.0, 0.0)  # away from the wrist singularity of q5 = 0
ANSWER_TIMEOUT_S = 3.0


class Cr1Line:
    """One request/answer at a time, as the controller expects, with timing."""

    def __init__(self, link: SerialLink, simulator: CR1Simulator) -> None:
        self.link = link
        self.simulator = simulator
        self.loop = asyncio.get_running_loop()

    async def ask(self, line: str | bytes) -> str:
        answer, _ = await self.timed(line)
        return answer

    async def timed(self, line: str | bytes) -> tuple[str, float]:
        """The answer (without CR) and the seconds from writing to its CR."""
        data = line if isinstance(line, bytes) else line.encode("ascii") + b"\r"
        started = self.loop.time()
        self.link.write(data)
        raw = await self.link.read_until(b"\r", timeout=ANSWER_TIMEOUT_S)
        return raw[:-1].decode("ascii"), self.loop.time() - started

    async def ask_all(self, *lines: str) -> list[str]:
        return [await self.ask(line) for line in lines]

    async def moving(self) -> bool:
        answer = await self.ask("1;1;DSTATE")
        assert answer[:3] in ("QoK", "Qok"), answer
        return bool(int(answer[3:5], 16) & 0x40)

    async def wait_until_still(self, timeout: float = 10.0) -> float:
        """Poll DSTATE until the RUN bit clears; returns the loop time of that answer."""
        deadline = self.loop.time() + timeout
        while await self.moving():
            assert self.loop.time() < deadline, "the move did not end"
        return self.loop.time()


@contextlib.asynccontextmanager
async def cr1_line(**simulator_options) -> AsyncIterator[Cr1Line]:
    simulator_options.setdefault("initial_q", READY_Q)
    async with CR1Simulator(**simulator_options) as simulator:
        link = await SerialLink.open(simulator.path, CR1_LINE)
        try:
            yield Cr1Line(link, simulator)
        finally:
            await link.close()


def numbers(answer: str, labels: tuple[str, ...]) -> list[float]:
    """Values after each label in a PPOSF/JPOSF answer."""
    fields = answer[3:].split(";;")[0].split(";")
    values = dict(zip(fields[::2], fields[1::2], strict=False))
    return [float(values[label]) for label in labels]
