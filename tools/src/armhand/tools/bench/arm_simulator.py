"""The CR1 simulator with a clock on its line: when each received line began (the driver's
write reached the pty, before the baud-rate pacing) and when its CR arrived (after it). The
arm bench and the arm tests use it to tell the time on the wire from the time before it.

Times are the event loop's (`time.monotonic()`)."""

from __future__ import annotations

import asyncio
from collections import deque
from dataclasses import dataclass

from armhand.arm.simulator import CR1Simulator

__all__ = ["ReceivedLine", "TimedCR1Simulator"]


@dataclass(frozen=True)
class ReceivedLine:
    text: str  # without the CR
    written_at: float  # the driver wrote its first byte (start of the line on the wire)
    complete_at: float  # ... and its CR arrived at the controller (paced at the baud)


class _LineClock:
    """Splits a byte stream into CR-terminated lines, noting when each one began."""

    def __init__(self) -> None:
        self._partial = bytearray()
        self._since = 0.0

    def feed(self, data: bytes, now: float) -> list[tuple[str, float]]:
        done = []
        while data:
            if not self._partial:
                self._since = now
            end = data.find(b"\r")
            if end < 0:
                self._partial.extend(data)
                break
            self._partial.extend(data[:end])
            text = bytes(self._partial).strip(b"\n").decode("latin-1")
            if text:
                done.append((text, self._since))
            self._partial.clear()
            data = data[end + 1:]
        return done


class TimedCR1Simulator(CR1Simulator):
    """The CR1 simulator, noting when each received line was written and when it arrived."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.received: deque[ReceivedLine] = deque(maxlen=100_000)
        self._reset_clocks()
        self._link.input_tap = self._tap  # raw arrivals at the pty, before the baud-rate pacing

    def _reset_clocks(self) -> None:
        self._written, self._arrived = _LineClock(), _LineClock()
        self._write_times: deque[float] = deque()

    def _tap(self, data: bytes, now: float) -> None:
        self._write_times.extend(since for _, since in self._written.feed(data, now))

    def _on_data(self, data: bytes) -> None:
        now = asyncio.get_running_loop().time()
        for text, _ in self._arrived.feed(data, now):
            written = self._write_times.popleft() if self._write_times else now
            self.received.append(ReceivedLine(text, written, now))
        super()._on_data(data)

    async def stop(self) -> None:
        await super().stop()
        self._reset_clocks()  # a replug starts clean
