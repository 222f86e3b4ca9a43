"""The one place that opens a serial port.

Both device servers (hand: SSC-32 at 115200 8N1, arm: CR1 at 9600 8E2) talk to their
controller through `SerialLink`, so the choice of asyncio serial library lives here
alone. pyserial-asyncio-fast is preferred (maintained fork, faster writes); the original
pyserial-asyncio has the same `create_serial_connection` API and serves as a fallback.

A pseudo-terminal path (the simulators') opens exactly like /dev/ttyUSB0.
"""

from __future__ import annotations

import asyncio
import logging
import os
import stat
import termios
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

try:  # the maintained fork first; both expose the same function
    from serial_asyncio_fast import create_serial_connection as _create_serial_connection
except ImportError:  # pragma: no cover - depends on the environment
    try:
        from serial_asyncio import create_serial_connection as _create_serial_connection  # type: ignore[no-redef]
    except ImportError:
        _create_serial_connection = None  # type: ignore[assignment]  # open() says what to install

__all__ = [
    "LineFraming",
    "SerialClosed",
    "SerialLink",
    "SerialTimeout",
    "is_pseudo_terminal",
]

_PARITIES = {"N": 0, "E": 1, "O": 1, "M": 1, "S": 1}
_DRAIN_POLL_S = 0.0005
_PTY_SLAVE_MAJORS = range(136, 144)  # Linux UNIX98_PTY_SLAVE_MAJOR and the 7 after it

_log = logging.getLogger(__name__)


def is_pseudo_terminal(url: str) -> bool:
    """True when `url` (after symlinks) is a Linux pty slave, i.e. a simulator's port."""
    try:
        info = os.stat(url)
    except OSError:
        return False
    return stat.S_ISCHR(info.st_mode) and os.major(info.st_rdev) in _PTY_SLAVE_MAJORS


@dataclass(frozen=True)
class LineFraming:
    """Baud rate and character framing of an asynchronous serial line.

    Kept here (not in a simulator) because the driver side and the simulated device side
    must agree on it, and the time a character takes on the wire follows from it.
    """

    baud: int
    data_bits: int = 8
    parity: str = "N"
    stop_bits: float = 1

    def __post_init__(self) -> None:
        if not isinstance(self.baud, int) or self.baud <= 0:
            raise ValueError(f"baud must be a positive int, got {self.baud!r}")
        if self.data_bits not in (5, 6, 7, 8):
            raise ValueError(f"data_bits must be 5..8, got {self.data_bits!r}")
        if self.parity not in _PARITIES:
            raise ValueError(f"parity must be one of {sorted(_PARITIES)}, got {self.parity!r}")
        if self.stop_bits not in (1, 1.5, 2):
            raise ValueError(f"stop_bits must be 1, 1.5 or 2, got {self.stop_bits!r}")

    @classmethod
    def parse(cls, baud: int, framing: str = "8N1") -> LineFraming:
        """`LineFraming.parse(9600, "8E2")`: the usual data-parity-stop notation."""
        text = framing.strip().upper()
        if len(text) < 3 or not text[0].isdigit():
            raise ValueError(f"framing must look like '8N1', got {framing!r}")
        stop = float(text[2:])
        return cls(baud, int(text[0]), text[1], int(stop) if stop.is_integer() else stop)

    @property
    def bits_per_char(self) -> float:
        """Start bit + data bits + parity bit + stop bits: 8N1 = 10, 8E2 = 12."""
        return 1 + self.data_bits + _PARITIES[self.parity] + self.stop_bits

    @property
    def char_time_s(self) -> float:
        """Seconds one character occupies the line."""
        return self.bits_per_char / self.baud

    def wire_time_s(self, n_bytes: int) -> float:
        """Seconds `n_bytes` back to back occupy the line."""
        return n_bytes * self.char_time_s

    def __str__(self) -> str:
        stop = int(self.stop_bits) if float(self.stop_bits).is_integer() else self.stop_bits
        return f"{self.baud} {self.data_bits}{self.parity}{stop}"


class SerialTimeout(TimeoutError):
    """A read did not complete in time. Bytes received so far stay buffered."""


class SerialClosed(ConnectionError):
    """The port is closed or the device went away (unplugged, simulator stopped)."""


def _settle(waiter: asyncio.Future[None]) -> None:
    if not waiter.done():
        waiter.set_result(None)


class _BufferingProtocol(asyncio.Protocol):
    """Collects received bytes; wakes the one reader waiting for more.

    A reader may say what it waits for (`ready`): the serial driver hands over bytes as
    the line delivers them, at 9600 baud often one per read, and waking the reader for
    each of them (a loop turn, a timeout armed and cancelled) cost more than everything
    else the arm server does at rest. The test is run on every arrival instead, which is
    a search in a buffer shorter than one answer."""

    def __init__(self) -> None:
        self.buffer = bytearray()
        self.transport: asyncio.Transport | None = None
        self.lost: BaseException | None = None
        self.closed = False
        self._waiter: asyncio.Future[None] | None = None
        self._ready: Callable[[], bool] | None = None
        self.closed_event = asyncio.Event()

    def connection_made(self, transport: asyncio.BaseTransport) -> None:
        self.transport = transport  # type: ignore[assignment]

    def data_received(self, data: bytes) -> None:
        self.buffer.extend(data)
        if self._ready is None or self._ready():
            self._wake()

    def connection_lost(self, exc: Exception | None) -> None:
        self.closed = True
        self.lost = exc
        self.closed_event.set()
        self._wake()

    def _wake(self) -> None:
        if self._waiter is not None:
            _settle(self._waiter)

    async def wait_for_data(self, ready: Callable[[], bool] | None = None, deadline: float | None = None) -> None:
        """Until bytes arrive (with `ready`: until it holds after an arrival), the link
        closes or the loop's clock reaches `deadline`, whichever comes first.

        The deadline is a timer on the waiter, not an `asyncio.timeout` around the await:
        this runs once per answer, and a timeout scope (a cancellation armed, rescheduled
        and undone) costs several times more. A cancellation of the reader still arrives
        as CancelledError from the await, never swallowed."""
        if self._waiter is not None:
            raise RuntimeError("another coroutine is already reading this serial link")
        loop = asyncio.get_running_loop()
        waiter = self._waiter = loop.create_future()
        self._ready = ready
        timer = None if deadline is None else loop.call_at(deadline, _settle, waiter)
        try:
            await waiter
        finally:
            self._waiter = None
            self._ready = None
            if timer is not None:
                timer.cancel()


class SerialLink:
    """An open serial port: write bytes, read a terminated reply or an exact count.

    Reads are cancellation-safe: a timeout leaves the partial reply in the buffer, so the
    caller decides whether to keep waiting or to `discard_input()` and resynchronise.
    One reader at a time (a device protocol is a request/reply sequence anyway).
    """

    def __init__(self, transport: asyncio.Transport, protocol: _BufferingProtocol, url: str,
                 framing: LineFraming) -> None:
        self._transport = transport
        self._protocol = protocol
        self.url = url
        self.framing = framing
        # Called with (seconds, characters) for each write -> completed read: the line's
        # health watch compares that with the wire time (a device answering too slowly).
        self.on_round_trip: Callable[[float, int], None] | None = None
        self._trip_started: float | None = None
        self._trip_chars = 0

    @classmethod
    async def open(cls, url: str, framing: LineFraming | None = None, *,
                   baudrate: int | None = None, **serial_kwargs: Any) -> SerialLink:
        """Open `url` (a device path such as /dev/ttyUSB0 or a pty, or a pyserial URL).

        `framing` defaults to 8N1 at `baudrate` (115200 when neither is given). Extra
        keyword arguments go to pyserial (e.g. `exclusive=True`, `rtscts=True`).
        Raises `SerialClosed` when the port cannot be opened.
        """
        if _create_serial_connection is None:
            raise RuntimeError("neither pyserial-asyncio-fast nor pyserial-asyncio is installed")
        if framing is None:
            framing = LineFraming(baudrate if baudrate is not None else 115200)
        elif baudrate is not None and baudrate != framing.baud:
            raise ValueError(f"baudrate {baudrate} contradicts framing {framing}")
        parity = framing.parity
        if parity != "N" and is_pseudo_terminal(url):
            # A pty has no parity: Linux drops PARENB, and then refuses (EINVAL) a
            # tcsetattr whose only change was that bit, which pyserial issues again when
            # asyncio makes the port non-blocking. The bytes are the same without it, so a
            # simulator's pty is opened without parity; a real port gets what was asked.
            _log.debug("%s is a pseudo-terminal: opening it without parity", url)
            parity = "N"
        protocol = _BufferingProtocol()
        loop = asyncio.get_running_loop()
        try:
            transport, _ = await _create_serial_connection(
                loop, lambda: protocol, url,
                baudrate=framing.baud, bytesize=framing.data_bits, parity=parity,
                stopbits=framing.stop_bits, **serial_kwargs,
            )
        except (OSError, termios.error) as exc:  # SerialException is an OSError
            raise SerialClosed(f"cannot open {url}: {exc}") from exc
        # The transport hands itself to the protocol with call_soon: let that run so that
        # `write` works immediately after `open` returns.
        await asyncio.sleep(0)
        return cls(transport, protocol, url, framing)

    @property
    def is_open(self) -> bool:
        return not self._protocol.closed and not self._transport.is_closing()

    async def wait_closed(self) -> None:
        """Until the port closes (closed here, or the device went away), without polling
        `is_open`: a watcher between exchanges then costs no wake-ups."""
        await self._protocol.closed_event.wait()

    @property
    def in_waiting(self) -> int:
        """Bytes received and not yet read."""
        return len(self._protocol.buffer)

    def _check_open(self) -> None:
        if not self.is_open:
            reason = f": {self._protocol.lost}" if self._protocol.lost else ""
            raise SerialClosed(f"{self.url} is closed{reason}")

    def write(self, data: bytes) -> None:
        """Queue `data` for sending; returns at once (see `drain`)."""
        self._check_open()
        if self._trip_started is None:
            self._trip_started = asyncio.get_running_loop().time()
            self._trip_chars = 0
        self._trip_chars += len(data)
        self._transport.write(bytes(data))

    async def drain(self) -> None:
        """Wait until the library has handed every queued byte to the OS."""
        while self.is_open and self._transport.get_write_buffer_size() > 0:
            await asyncio.sleep(_DRAIN_POLL_S)
        self._check_open()

    async def read_until(self, separator: bytes = b"\r", timeout: float | None = None) -> bytes:
        """Bytes up to and including `separator`."""
        if not separator:
            raise ValueError("separator must not be empty")

        buffer = self._protocol.buffer

        def take() -> bytes | None:
            index = buffer.find(separator)
            if index < 0:
                return None
            end = index + len(separator)
            data = bytes(buffer[:end])
            del buffer[:end]
            return data

        return await self._read(take, lambda: separator in buffer, timeout, f"{separator!r}")

    async def read_exactly(self, n: int, timeout: float | None = None) -> bytes:
        """Exactly `n` bytes."""
        if n < 0:
            raise ValueError("n must be >= 0")

        buffer = self._protocol.buffer

        def take() -> bytes | None:
            if len(buffer) < n:
                return None
            data = bytes(buffer[:n])
            del buffer[:n]
            return data

        return await self._read(take, lambda: len(buffer) >= n, timeout, f"{n} bytes")

    def _round_trip_done(self, now: float, received: int) -> None:
        started, self._trip_started = self._trip_started, None
        if started is not None and self.on_round_trip is not None:
            self.on_round_trip(now - started, self._trip_chars + received)

    def discard_input(self) -> bytes:
        """Take every buffered received byte (possibly none) without waiting; used to
        resynchronise after a timeout or a protocol error."""
        self._trip_started = None  # a round trip that timed out measures nothing
        data = bytes(self._protocol.buffer)
        self._protocol.buffer.clear()
        return data

    async def discard_until_quiet(self, quiet_s: float, limit_s: float) -> bytes:
        """Discard input until none has arrived for `quiet_s` (at most `limit_s` in all):
        after a timeout the rest of a late answer may still be on its way, and must not be
        read as the answer to the next request."""
        loop = asyncio.get_running_loop()
        deadline = loop.time() + limit_s
        discarded = bytearray(self.discard_input())
        while self.is_open and loop.time() < deadline:
            try:
                async with asyncio.timeout(min(quiet_s, max(0.0, deadline - loop.time()))):
                    await self._protocol.wait_for_data()
            except TimeoutError:
                break
            discarded += self.discard_input()
        return bytes(discarded)

    async def _read(self, take: Callable[[], bytes | None], ready: Callable[[], bool], timeout: float | None,
                    what: str) -> bytes:
        loop = asyncio.get_running_loop()
        deadline = None if timeout is None else loop.time() + timeout
        while True:
            data = take()
            if data is not None:
                self._round_trip_done(loop.time(), len(data))
                return data
            # Data that arrived before the link closed is still served above.
            self._check_open()
            if deadline is not None and loop.time() >= deadline:
                raise SerialTimeout(f"no {what} from {self.url} within {timeout} s "
                                    f"({len(self._protocol.buffer)} bytes buffered)")
            # Not asyncio.wait_for: on Python 3.11 it can swallow a cancellation that
            # arrives together with the data, and a cancelled poll loop would then run on
            # forever. The waiter's own deadline has no such race (see wait_for_data).
            await self._protocol.wait_for_data(ready, deadline)

    async def close(self) -> None:
        """Close the port and wait until the library has released it."""
        if not self._protocol.closed:
            self._transport.close()
            loop = asyncio.get_running_loop()
            deadline = loop.time() + 2.0
            while not self._protocol.closed and loop.time() < deadline:
                try:
                    async with asyncio.timeout(0.1):
                        await self._protocol.wait_for_data()
                except (TimeoutError, RuntimeError):
                    await asyncio.sleep(0.01)

    async def __aenter__(self) -> SerialLink:
        return self

    async def __aexit__(self, *exc_info: object) -> None:
        await self.close()

    def __repr__(self) -> str:
        state = "open" if self.is_open else "closed"
        return f"SerialLink({self.url!r}, {self.framing}, {state})"
