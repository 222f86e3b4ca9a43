"""A pseudo-terminal that behaves like a serial line, for device simulators.

The simulator holds the master side; a driver opens the slave path (`/dev/pts/N`, or a
stable symlink) exactly as it would open /dev/ttyUSB0.

A pty moves bytes instantly and ignores the baud rate, so a simulator fed straight from it
would answer far faster than the real device. `PtyLink` therefore paces both directions
to the configured framing: a byte is handed over only once its last bit would have
crossed a real line (8N1 at 115200: 86.8 µs a character; 8E2 at 9600: 1.25 ms).
A reply of k bytes thus never arrives sooner than k character times after it was sent.

The bytes of one write (an answer) go over together, when the last of them is due, rather
than one by one: the reader then wakes once per answer instead of once per character
(at 9600 baud a timer, a pty write and a driver wake-up every 1.25 ms cost more CPU than
the rest of the cell at rest). No byte arrives earlier than a real line would deliver it;
the earlier bytes of an answer arrive later, which no request/answer driver can tell
from a device that answers a little slower, since it reads up to the terminator anyway.

Shared by the SSC-32 (115200 8N1) and CR1 (9600 8E2) simulators.
"""

from __future__ import annotations

import asyncio
import contextlib
import errno
import logging
import os
import termios
import tty
from collections.abc import Callable
from pathlib import Path
from typing import Any

from armhand.runtime.line_faults import LineFaults
from armhand.runtime.serial_link import LineFraming

__all__ = ["LinkPathInUse", "PtyLink"]

_log = logging.getLogger(__name__)
_READ_CHUNK = 4096
# termios speed constant -> baud rate, e.g. termios.B9600 -> 9600
_BAUD_OF_SPEED = {getattr(termios, name): int(name[1:]) for name in dir(termios)
                  if name.startswith("B") and name[1:].isdigit()}


class LinkPathInUse(FileExistsError):
    """The requested symlink path exists and is not a symlink we may replace."""


class _Pacer:
    """Releases queued bytes no faster than one per character time.

    Bytes queued while the line is idle start at once; bytes queued while earlier ones are
    still "on the wire" follow them back to back, as a UART shifts them out. They are
    released in bursts (see `release_at`): when the last byte pending at the time of asking
    is due, everything due then goes at once.
    """

    def __init__(self, char_time_s: float) -> None:
        self.char_time_s = char_time_s
        self.pending = bytearray()
        self._head_start = 0.0  # when the first pending byte's start bit goes out
        self._line_free_at = 0.0  # when the last released byte's stop bit ended

    def queue(self, data: bytes, now: float) -> None:
        if not self.pending:
            self._head_start = max(now, self._line_free_at)
        self.pending.extend(data)

    def take_due(self, now: float) -> bytes:
        """The pending bytes whose last bit has arrived by `now`."""
        if not self.pending:
            return b""
        # The small epsilon absorbs float error in the product, not timing slack.
        due = int((now - self._head_start) / self.char_time_s + 1e-9)
        due = max(0, min(due, len(self.pending)))
        if due == 0:
            return b""
        data = bytes(self.pending[:due])
        del self.pending[:due]
        self._line_free_at = self._head_start + due * self.char_time_s
        self._head_start = self._line_free_at
        return data

    def release_at(self) -> float | None:
        """When every byte pending now has crossed the line (None if nothing is pending).

        One wake-up per burst, not per character; bytes queued after this was asked follow
        in the next burst, so a later write never holds back an earlier one."""
        return self._head_start + len(self.pending) * self.char_time_s if self.pending else None

    def clear(self) -> None:
        self.pending.clear()


class PtyLink:
    """A raw-mode pseudo-terminal, paced to `framing`, driven from an asyncio loop.

    `on_data(bytes)` is called (in the loop) with input as it "arrives" at the baud rate;
    `write(bytes)` queues output, sent at the baud rate. `link_path`, when given, is a
    symlink to the slave made on `open()` and removed on `close()`, so users can point a
    driver at a stable name.
    """

    def __init__(self, framing: LineFraming, on_data: Callable[[bytes], None], *,
                 link_path: str | os.PathLike[str] | None = None,
                 pace_input: bool = True, call_at: Callable[..., Any] | None = None) -> None:
        self.framing = framing
        # What times the output (the loop's call_at unless given: a simulator may bring a
        # finer timer; asyncio's wait up to 1 ms late). Returns a handle with cancel().
        self._call_at = call_at
        self.link_path = Path(link_path) if link_path is not None else None
        self._on_data = on_data
        self._pace_input = pace_input
        # Benchmarks and fault tests watch raw arrivals here: (bytes, loop time on arrival).
        self.input_tap: Callable[[bytes, float], None] | None = None
        self._master: int | None = None
        self._slave: int | None = None
        self._slave_path: str | None = None
        self._loop: asyncio.AbstractEventLoop  # set by open(): nothing is queued, read or timed before it
        self._output = _Pacer(framing.char_time_s)
        self._input = _Pacer(framing.char_time_s)
        self._output_timer: Any = None  # the handle `call_at` returned
        self._input_timer: asyncio.TimerHandle | None = None
        self.dropped_output_bytes = 0  # bytes lost because nobody read the slave (overrun)
        self.faults = LineFaults()  # fault switches: every answer passes through them

    @property
    def path(self) -> str:
        """The slave device path, e.g. /dev/pts/5."""
        if self._slave_path is None:
            raise RuntimeError("pty link is not open")
        return self._slave_path

    @property
    def is_open(self) -> bool:
        return self._master is not None

    async def open(self) -> str:
        """Create the pty (and the symlink); start reading. Returns the slave path."""
        if self._master is not None:
            return self.path
        self._loop = asyncio.get_running_loop()
        master, slave = os.openpty()
        try:
            # Raw on the slave: no echo, no CR->NL translation, no line buffering, so any
            # client (pyserial, picocom, cat) sees the bytes the simulator sends.
            tty.setraw(slave)
            self._set_slave_speed(slave)
            os.set_blocking(master, False)
            slave_path = os.ttyname(slave)
            if self.link_path is not None:
                _make_symlink(self.link_path, slave_path)
        except BaseException:
            os.close(master)
            os.close(slave)
            raise
        # The slave fd stays open on purpose: with no slave open the master reads EIO, so a
        # driver closing and reopening the port would otherwise kill the simulator.
        self._master, self._slave, self._slave_path = master, slave, slave_path
        self._loop.add_reader(master, self._read_ready)
        _log.debug("pty %s open at %s", slave_path, self.framing)
        return slave_path

    def _set_slave_speed(self, slave: int) -> None:
        # Cosmetic (a pty ignores it) but `stty -F` then shows the simulated baud.
        speed = getattr(termios, f"B{self.framing.baud}", None)
        if speed is None:
            return
        attrs = termios.tcgetattr(slave)
        attrs[4] = attrs[5] = speed
        termios.tcsetattr(slave, termios.TCSANOW, attrs)

    def peer_baud(self) -> int | None:
        """The baud rate the driver set on the slave (a pty keeps it), None if unknown."""
        if self._slave is None:
            return None
        return _BAUD_OF_SPEED.get(termios.tcgetattr(self._slave)[5])

    def write(self, data: bytes) -> None:
        """Queue `data`; it leaves at the configured baud rate."""
        if self._master is None or not data:
            return
        data = self.faults.outgoing(data)
        if not data:
            return
        self._output.queue(data, self._loop.time())
        self._schedule_output()

    def set_output_slowdown(self, factor: float) -> None:
        """Output `factor` times slower than the framing says (the 'slow' fault)."""
        self.faults.slow_factor = factor
        self._output.char_time_s = self.framing.char_time_s * factor

    @property
    def output_pending(self) -> int:
        """Bytes queued and not yet on the "wire"."""
        return len(self._output.pending)

    async def drain(self) -> None:
        """Wait until every queued output byte has been sent."""
        while self._master is not None and (when := self._output.release_at()) is not None:
            await asyncio.sleep(max(when - self._loop.time(), self.framing.char_time_s))

    def _schedule_output(self) -> None:
        if self._output_timer is None:
            when = self._output.release_at()
            if when is not None:
                self._output_timer = (self._call_at or self._loop.call_at)(when, self._release_output)

    def _release_output(self) -> None:
        self._output_timer = None
        if self._master is None:
            return
        data = self._output.take_due(self._loop.time())
        if data:
            try:
                written = os.write(self._master, data)
            except BlockingIOError:
                written = 0
            except OSError as exc:
                _log.warning("pty write failed: %s", exc)
                written = len(data)
            # A full pty buffer means the client does not read: a real UART overruns and
            # loses those bytes too, so they are dropped rather than delivered late.
            self.dropped_output_bytes += len(data) - written
        self._schedule_output()

    def _read_ready(self) -> None:
        if self._master is None:  # the reader is removed before the master is closed
            return
        try:
            data = os.read(self._master, _READ_CHUNK)
        except BlockingIOError:
            return
        except OSError as exc:
            if exc.errno == errno.EIO:  # no slave open: cannot happen while we hold ours
                return
            raise
        if not data:
            return
        if self.input_tap is not None:
            self.input_tap(data, self._loop.time())
        if not self._pace_input:
            self._on_data(data)
            return
        self._input.queue(data, self._loop.time())
        self._schedule_input()

    def _schedule_input(self) -> None:
        if self._input_timer is None:
            when = self._input.release_at()
            if when is not None:
                self._input_timer = self._loop.call_at(when, self._release_input)

    def _release_input(self) -> None:
        self._input_timer = None
        if self._master is None:
            return
        data = self._input.take_due(self._loop.time())
        if data:
            self._on_data(data)
        self._schedule_input()

    async def close(self) -> None:
        """Stop, close both ends (the driver then sees the device vanish), remove the link."""
        if self._master is None:
            return
        for timer in (self._output_timer, self._input_timer):
            if timer is not None:
                timer.cancel()
        self._output_timer = self._input_timer = None
        self._output.clear()
        self._input.clear()
        self._loop.remove_reader(self._master)
        if self.link_path is not None:
            _remove_symlink(self.link_path, self._slave_path)
        master, slave = self._master, self._slave
        self._master = self._slave = None
        os.close(master)
        if slave is not None:  # opened together with the master
            os.close(slave)
        _log.debug("pty %s closed", self._slave_path)

    async def __aenter__(self) -> PtyLink:
        await self.open()
        return self

    async def __aexit__(self, *exc_info: object) -> None:
        await self.close()


def _make_symlink(link: Path, target: str) -> None:
    """Point `link` at `target`; a stale symlink (e.g. from a killed run) is replaced."""
    if link.exists() and not link.is_symlink():
        raise LinkPathInUse(f"{link} exists and is not a symlink; refusing to replace it")
    temporary = link.with_name(f".{link.name}.{os.getpid()}.tmp")
    with contextlib.suppress(FileNotFoundError):
        temporary.unlink()
    os.symlink(target, temporary)
    os.replace(temporary, link)  # atomic: a client never sees the name missing


def _remove_symlink(link: Path, target: str | None) -> None:
    """Remove `link` only if it still points at our pty (another run may own it now)."""
    with contextlib.suppress(OSError):
        if link.is_symlink() and os.readlink(link) == target:
            link.unlink()
