"""SSC-32 simulator on a pseudo-terminal: the hand server's stand-in for the real board.

The pty and the pacing of the answers come from `armhand.runtime.pty_link`; when each
received line arrives from `incoming_wire` (one moment per line at the baud: the board
reads and executes lines while it is still sending the answer to an earlier one); the
command syntax from `parser` (its own, not the driver's); the servo behaviour from
`model`. This module only wires them to the event loop's clock.

In-process use (tests, demos)::

    async with Ssc32Simulator(link_path="/tmp/ssc32") as sim:
        ...  # open sim.path (or the link) with armhand.runtime.serial_link
        sim.pulses()  # current pulses, sim.moving, sim.received_lines, ...

or `await sim.run()` to serve until cancelled.
"""

from __future__ import annotations

import asyncio
import itertools
import logging
import os
import time
from collections import deque
from collections.abc import Mapping

from armhand.hand.calibration_file import default_calibration
from armhand.hand.precise_timer import PreciseTimer
from armhand.hand.simulator.incoming_wire import IncomingWire, LineStart
from armhand.hand.simulator.model import DEFAULT_VERSION, Ssc32Model
from armhand.hand.simulator.parser import SimLine, Ssc32LineReader
from armhand.runtime.line_faults import FaultSwitches
from armhand.runtime.pty_link import PtyLink
from armhand.runtime.serial_link import LineFraming

__all__ = ["SSC32_BAUD_RATES", "Ssc32Simulator"]

SSC32_BAUD_RATES = (2400, 9600, 38400, 115200)  # the board's jumper settings
_HISTORY = 1000  # lines kept for inspection; bounded so a long run does not grow forever
_BAUD_CHECK_S = 1.0  # how often the driver's baud setting is looked at (a syscall)
# Lines arriving within this many characters of each other are handed to the board together
# (one timer, one answer burst: a wake-up less here and in the driver for every poll).
_MERGE_CHARS = 3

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
        # The pty delivers raw; the line's timing is this simulator's own (one moment a line).
        self._pace_input = pace_input
        self._wire = IncomingWire(self.framing.char_time_s)
        # Both directions timed to the microsecond (see precise_timer): the loop's own timers
        # run up to 1 ms late, a board answering that late would be slower than the real one.
        self._output_timer = PreciseTimer()
        self._link = PtyLink(self.framing, self._from_pty, link_path=link_path, pace_input=False,
                             call_at=self._output_timer.call_at)
        self._loop: asyncio.AbstractEventLoop | None = None
        self.received_lines: deque[SimLine] = deque(maxlen=_HISTORY)
        # Where each line began on the (simulated) wire, in order: benchmarks time the first
        # byte of a command on the line from it.
        self.line_starts: deque[LineStart] = deque(maxlen=_HISTORY)
        self.bytes_received = 0
        self._warned_baud: int | None = None
        self._baud_checked_at = -_BAUD_CHECK_S
        # Pieces of lines on their way over the (simulated) wire: (when arrived, bytes).
        self._incoming: deque[tuple[float, bytes]] = deque()
        self._incoming_timer: PreciseTimer | None = None
        self._incoming_clock = PreciseTimer()
        self._arrival: float | None = None  # when the bytes being handed over arrived
        self._answers: list[bytes] | None = None  # answers of the pieces being handed over

    # -- lifecycle ------------------------------------------------------------------------

    async def start(self) -> str:
        """Create the pty (and the link); returns the pty path. Idempotent."""
        self._loop = asyncio.get_running_loop()
        if not self._link.is_open:
            self._reader = Ssc32LineReader()  # a half line from before an unplug is gone
            self._wire = IncomingWire(self.framing.char_time_s)
        path = await self._link.open()
        _log.info("ssc32 simulator on %s (%s)%s", path, self.framing,
                  f", link {self.link_path}" if self.link_path else "")
        return path

    async def stop(self) -> None:
        """Close the pty: a driver that has it open sees the device vanish (like unplugging
        the USB cable). Servo state is kept, as a powered board keeps it; `start()` again
        makes a new pty (and re-points the link)."""
        # Lines still on their way are lost with the cable.
        self._incoming.clear()
        if self._incoming_timer is not None:
            self._incoming_timer.cancel()
            self._incoming_timer = None
        await self._link.close()
        self._incoming_clock.close()
        self._output_timer.close()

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

    def _from_pty(self, data: bytes) -> None:
        now = self._now()
        if now - self._baud_checked_at >= _BAUD_CHECK_S:
            self._baud_checked_at = now
            self._check_peer_baud()
        if not self._pace_input or self._loop is None:
            self.line_starts.append(LineStart(now, data[0]))
            self._on_data(data)
            return
        pieces, starts = self._wire.arrive(data, now)
        self.line_starts.extend(starts)
        self._incoming.extend(pieces)
        self._schedule_incoming()

    def _schedule_incoming(self) -> None:
        """One timer for the lines due together: a line followed within `_MERGE_CHARS`
        characters by the next waits for it (a QP line and the Q behind it), so their answers
        leave in one write, the first one at most that late and never early; each line still
        acts at its own moment (see _deliver_due)."""
        if self._incoming_timer is None and self._incoming and self._loop is not None:
            window = _MERGE_CHARS * self.framing.char_time_s
            when = self._incoming[0][0]
            for due, _piece in itertools.islice(self._incoming, 1, None):
                if due - when > window:
                    break
                when = due
            self._incoming_timer = self._incoming_clock.call_at(when, self._deliver_due)

    def _deliver_due(self) -> None:
        """Every piece that has arrived by now, in order, in one go: the answers of lines
        that arrived together (a QP line and the Q behind it) leave as one write."""
        self._incoming_timer = None
        now = self._now()
        answers: list[bytes] = []
        self._answers = answers
        try:
            while self._incoming and self._incoming[0][0] <= now:
                due, piece = self._incoming.popleft()
                # The board acts when the line's CR arrived, not when this loop got round to it.
                self._arrival = due
                self._on_data(piece)
        finally:
            self._arrival = None
            self._answers = None
        if answers:
            self._link.write(b"".join(answers))
        self._schedule_incoming()

    def _answer(self, reply: bytes) -> None:
        if self._answers is not None:
            self._answers.append(reply)
        else:
            self._link.write(reply)

    def _on_data(self, data: bytes) -> None:
        """Bytes that have arrived over the line (whole lines, or the start of one)."""
        self.bytes_received += len(data)
        now = self._arrival if self._arrival is not None else self._now()
        for line in self._reader.feed(data):
            self.received_lines.append(line)
            if line.command is None:
                _log.debug("ignored %r", line.raw)
                continue
            reply = self.model.execute(line.command, now)
            _log.debug("%r -> %r", line.raw, reply)
            if reply:
                self._answer(reply)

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
