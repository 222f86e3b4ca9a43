"""SSC-32 simulator on a pseudo-terminal: the hand server's stand-in for the real board.

The pty and the baud-rate pacing come from `armhand.runtime.pty_link`; the command
syntax from `parser` (its own, not the driver's); the servo behaviour from
`model`. This module only wires them to the event loop's clock.

In-process use (tests, demos)::

    async with Ssc32Simulator(link_path="/tmp/ssc32") as sim:
        ...  # open sim.path (or the link) with armhand.runtime.serial_link
        sim.pulses()  # current pulses, sim.moving, sim.received_lines, ...

or `await sim.run()` to serve until cancelled.
"""

from __future__ import annotations

import asyncio
import logging
import os
import time
from collections import deque
from collections.abc import Mapping

from armhand.hand.calibration_file import default_calibration
from armhand.hand.simulator.model import DEFAULT_VERSION, Ssc32Model
from armhand.hand.simulator.parser import SimLine, Ssc32LineReader
from armhand.runtime.line_faults import FaultSwitches
from armhand.runtime.pty_link import PtyLink
from armhand.runtime.serial_link import LineFraming

__all__ = ["SSC32_BAUD_RATES", "Ssc32Simulator"]

SSC32_BAUD_RATES = (2400, 9600, 38400, 115200)  # the board's jumper settings
_HISTORY = 1000  # lines kept for inspection; bounded so a long run does not grow forever

_log = logging.getLogger(__name__)


class Ssc32Simulator(FaultSwitches):
    """A simulated SSC-32 behind a pty at `baud` 8N1, with the line fault switches
    (`inject` / `clear`, see armhand.runtime.line_faults).

    `own_speed_us_per_s`: channel -> the servo's own speed as a pulse rate, used for
    moves with neither S nor T; default: the TALOS wiring and servos from the packaged
    calibration (SG90 for every unlisted channel).
    `initial_pulses`: channel -> pulse known at start; default none, so the first move of
    each servo jumps, as after power-up.
    """

    def __init__(self, *, baud: int = 115200, link_path: str | os.PathLike[str] | None = None,
                 own_speed_us_per_s: Mapping[int, float] | None = None,
                 initial_pulses: Mapping[int, int] | None = None,
                 version: str = DEFAULT_VERSION, pace_input: bool = True) -> None:
        if baud not in SSC32_BAUD_RATES:
            _log.warning("baud %s is not one of the SSC-32's jumper settings %s", baud, SSC32_BAUD_RATES)
        if own_speed_us_per_s is None:
            own_speed_us_per_s = _talos_own_speeds()
        self.model = Ssc32Model(own_speed_us_per_s, initial_pulses=initial_pulses, version=version)
        self.framing = LineFraming(baud)  # 8N1
        self._reader = Ssc32LineReader()
        self._link = PtyLink(self.framing, self._on_data, link_path=link_path, pace_input=pace_input)
        self._loop: asyncio.AbstractEventLoop | None = None
        self.received_lines: deque[SimLine] = deque(maxlen=_HISTORY)
        self.bytes_received = 0
        self._warned_baud: int | None = None

    # -- lifecycle ------------------------------------------------------------------------

    async def start(self) -> str:
        """Create the pty (and the link); returns the pty path. Idempotent."""
        self._loop = asyncio.get_running_loop()
        if not self._link.is_open:
            self._reader = Ssc32LineReader()  # a half line from before an unplug is gone
        path = await self._link.open()
        _log.info("ssc32 simulator on %s (%s)%s", path, self.framing,
                  f", link {self.link_path}" if self.link_path else "")
        return path

    async def stop(self) -> None:
        """Close the pty: a driver that has it open sees the device vanish (like unplugging
        the USB cable). Servo state is kept, as a powered board keeps it; `start()` again
        makes a new pty (and re-points the link)."""
        await self._link.close()

    async def run(self) -> None:
        """Serve until cancelled; closes the pty on the way out."""
        await self.start()
        try:
            await asyncio.Event().wait()
        finally:
            await self.stop()

    async def __aenter__(self) -> Ssc32Simulator:
        await self.start()
        return self

    async def __aexit__(self, *exc_info: object) -> None:
        await self.stop()

    @property
    def pty(self) -> PtyLink:
        """The pseudo-terminal link (its `input_tap` sees raw arrivals, for benchmarks)."""
        return self._link

    @property
    def path(self) -> str:
        return self._link.path

    @property
    def link_path(self) -> str | None:
        return None if self._link.link_path is None else str(self._link.link_path)

    @property
    def is_running(self) -> bool:
        return self._link.is_open

    # -- state for tests ------------------------------------------------------------------

    def _now(self) -> float:
        # The loop's clock is what ramps were started with (monotonic for asyncio loops).
        return self._loop.time() if self._loop is not None else time.monotonic()

    def pulses(self) -> dict[int, int]:
        """Channel -> current pulse (µs, interpolated) of every channel whose pulse is on."""
        return self.model.pulses(self._now())

    def pulse(self, channel: int) -> float:
        return self.model.pulse(channel, self._now())

    def targets(self) -> dict[int, int]:
        return self.model.targets()

    @property
    def moving(self) -> bool:
        return self.model.is_moving(self._now())

    @property
    def ignored_lines(self) -> list[bytes]:
        """Lines received that the firmware would ignore (garbage, malformed commands)."""
        return [line.raw for line in self.received_lines if line.command is None]

    async def wait_idle(self, timeout: float | None = None) -> None:
        """Wait until no servo is moving."""
        async def idle() -> None:
            while self.moving:
                end = self.model.moves_end_at() or self._now()
                await asyncio.sleep(max(end - self._now(), 0.001))
        await asyncio.wait_for(idle(), timeout)

    # -- data path ------------------------------------------------------------------------

    def _on_data(self, data: bytes) -> None:
        self.bytes_received += len(data)
        self._check_peer_baud()
        now = self._now()
        for line in self._reader.feed(data):
            self.received_lines.append(line)
            if line.command is None:
                _log.debug("ignored %r", line.raw)
                continue
            reply = self.model.execute(line.command, now)
            _log.debug("%r -> %r", line.raw, reply)
            if reply:
                self._link.write(reply)

    def _check_peer_baud(self) -> None:
        # A pty carries bytes whatever the baud; a real board would read garbage. Say so.
        peer = self._link.peer_baud()
        if peer is not None and peer != self.framing.baud and peer != self._warned_baud:
            self._warned_baud = peer
            _log.warning("driver set %s baud, simulated SSC-32 runs at %s: a real board "
                         "would not understand it", peer, self.framing.baud)


def _talos_own_speeds() -> dict[int, float]:
    # Only the hand's servo data (which servo sits on which channel) is borrowed; nothing
    # of the driver's protocol code.
    return default_calibration().own_speed_us_per_s()
