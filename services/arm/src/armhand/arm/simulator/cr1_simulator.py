"""CR1-571 simulator on a pseudo-terminal: the arm server's stand-in for the real controller.

The pty and the pacing at the line's baud rate and framing come from
`armhand.runtime.pty_link` (9600 8E2 = 12 bits a character = 800 characters/s, both
ways), the behaviour from `controller.CR1Controller`; this module joins them to the event
loop's clock. A line is handled when its CR has "arrived"; the answer is queued at once
and leaves at the baud rate.

In-process use (tests, demos)::

    async with CR1Simulator(link_path="/tmp/cr1") as sim:
        ...  # open sim.path with armhand.runtime.serial_link
        sim.snapshot()  # joints, pose, servo, alarm, ...
"""

from __future__ import annotations

import asyncio
import logging
import os
from typing import Self

from armhand.arm.simulator import alarms
from armhand.arm.simulator.controller import (
    INITIAL_Q,
    ControllerSnapshot,
    CR1Controller,
)
from armhand.kinematics import RV2A
from armhand.kinematics.warm import warmup_in_thread
from armhand.runtime.line_faults import LINE_FAULTS, FaultSwitches
from armhand.runtime.pty_link import PtyLink
from armhand.runtime.serial_link import LineFraming

__all__ = ["CR1_FRAMING", "CR1Simulator"]

CR1_FRAMING = "8E2"
_MAX_PENDING_BYTES = 1024  # far beyond a 255-byte line: noise, dropped

_log = logging.getLogger(__name__)


class CR1Simulator(FaultSwitches):
    """A simulated CR1 behind a pty.

    `speed_factor` > 1 runs the simulated clock (and so every move) that much faster than
    real time, for quick demos; the link stays paced at its real baud rate. Default 1.

    Fault switches (`inject` / `clear`, see armhand.runtime.line_faults): the line faults,
    plus `alarm` (value: its number, default 1010 collision detected), which stops a
    running move and stays pending until RSTALRM, as on the real controller.
    """

    def __init__(self, *, baud: int = 9600, framing: str = CR1_FRAMING,
                 link_path: str | os.PathLike[str] | None = None, speed_factor: float = 1.0,
                 robot: RV2A | None = None, initial_q=INITIAL_Q, pace_input: bool = True) -> None:
        if not speed_factor > 0:
            raise ValueError(f"speed_factor must be positive, got {speed_factor}")
        self.framing = LineFraming.parse(baud, framing)
        self.speed_factor = float(speed_factor)
        self.controller = CR1Controller(robot=robot, initial_q=initial_q)
        self._link = PtyLink(self.framing, self._on_data, link_path=link_path, pace_input=pace_input)
        self._buffer = bytearray()
        self._loop: asyncio.AbstractEventLoop | None = None
        self._clock_origin = 0.0
        self.lines_received = 0

    @property
    def path(self) -> str:
        return self._link.path

    @property
    def link_path(self):
        return self._link.link_path

    @property
    def is_open(self) -> bool:
        return self._link.is_open

    def now(self) -> float:
        """The simulated controller's clock, seconds since start."""
        if self._loop is None:
            return 0.0
        return (self._loop.time() - self._clock_origin) * self.speed_factor

    def loop_time_of(self, controller_t: float) -> float:
        """The event loop's time of a moment on the controller's clock (e.g. a motion's
        `started_at`), to compare with other devices simulated in the same process."""
        return self._clock_origin + controller_t / self.speed_factor

    def snapshot(self) -> ControllerSnapshot:
        return self.controller.snapshot(self.now())

    @property
    def pty(self) -> PtyLink:
        """The pseudo-terminal (benchmarks and fault tests watch its raw input)."""
        return self._link

    # -- faults ---------------------------------------------------------------------------

    def fault_kinds(self) -> tuple[str, ...]:
        return (*LINE_FAULTS, "alarm")

    async def inject(self, fault: str, value: float | None = None) -> None:
        if fault == "alarm":
            self.controller.raise_alarm(alarms.COLLISION_DETECTED if value is None else int(value), self.now())
            return
        await super().inject(fault, value)

    async def _clear_device_fault(self, kind: str) -> None:
        pass  # an alarm stays pending until the driver resets it (RSTALRM), as on the real CR1

    # -- lifecycle ------------------------------------------------------------------------

    async def start(self) -> str:
        """Create the pty (and the link) and load the motion model's kernels; returns the pty
        path once both are done."""
        if self._loop is None:
            self._loop = asyncio.get_running_loop()
            self._clock_origin = self._loop.time()
        # The pty first, so that a driver starting beside us opens it and handshakes (VER,
        # DSTATE, JPOSF, PPOSF: no kernel needed, the plain FK formula) while the kernels
        # load in a thread. Ready (this returns, `sim cr1` prints its line) only once they
        # are: loaded behind a move, the first move stalled the loop for seconds on numba's
        # compiler lock, or with the kernels' plain copies an MVS's path took ~50 ms on the
        # loop and the driver saw a slow line.
        loading = warmup_in_thread(envelope=False, batch=False)
        path = await self._link.open()
        await loading
        _log.info("cr1 simulator on %s (%s)%s", path, self.framing,
                  f", link {self.link_path}" if self.link_path else "")
        return path

    async def stop(self) -> None:
        """Close the pty: a driver that has it open sees the device vanish (like unplugging)."""
        await self._link.close()
        self._buffer.clear()

    async def __aenter__(self) -> Self:
        await self.start()
        return self

    async def __aexit__(self, *exc_info: object) -> None:
        await self.stop()

    # -- the line -------------------------------------------------------------------------

    def _on_data(self, data: bytes) -> None:
        self._buffer.extend(data)
        while True:
            end = self._buffer.find(b"\r")
            if end < 0:
                break
            raw = bytes(self._buffer[:end]).strip(b"\n")
            del self._buffer[: end + 1]
            if raw:
                self._answer(raw)
        if len(self._buffer) > _MAX_PENDING_BYTES:
            _log.warning("dropping %d bytes received without CR", len(self._buffer))
            self._buffer.clear()

    def _answer(self, raw: bytes) -> None:
        self.lines_received += 1
        line = raw.decode("latin-1")  # any byte maps to a char; non-ASCII is then "unknown"
        try:
            answer = self.controller.handle(line, self.now())
        except Exception:  # a simulator bug must not leave the driver waiting for an answer
            _log.exception("cr1 simulator failed on %r", line)
            answer = "QeR6010"
        _log.debug("cr1 <- %r -> %r", line, answer)
        self._link.write(answer.encode("latin-1") + b"\r")
