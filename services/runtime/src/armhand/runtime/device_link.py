"""A device's serial line, kept open: reconnect with backoff, one exchange at a time,
STOPs before commands before polls (see line_arbiter).

Device servers never touch `SerialLink` directly; they hand `exchange` a coroutine that
writes and reads. When the line goes away (port closed, unplugged, the device stops
answering) the link reports `connected = False`, refuses exchanges with `NotConnected`,
and keeps trying to reopen the port."""

from __future__ import annotations

import asyncio
import contextlib
from collections.abc import Awaitable, Callable
from typing import TypeVar

from armhand.runtime.line_arbiter import LineArbiter, StoppedFirst
from armhand.runtime.line_health import FaultHandler, LineHealth
from armhand.runtime.logs import EventLog
from armhand.runtime.serial_link import LineFraming, SerialClosed, SerialLink, SerialTimeout

__all__ = ["ChangeHandler", "DeviceLink", "Handshake", "LineArbiter", "NotConnected", "StoppedFirst"]

T = TypeVar("T")
Handshake = Callable[[SerialLink], Awaitable[None]]
ChangeHandler = Callable[[bool, str], None]


# After a timeout or an unreadable answer, the line counts as quiet once nothing arrived
# for this long (at least, or this many character times); never waited for longer than the limit.
_RESYNC_QUIET_MIN_S = 0.05
_RESYNC_QUIET_CHARS = 10
_RESYNC_LIMIT_S = 1.0


class NotConnected(Exception):
    """The device's line is down; nothing was sent."""


class DeviceLink:
    """Opens `url`, runs `handshake` (which must raise if the device does not answer), and
    keeps the line up. `on_change(connected, reason)` runs on every transition;
    `on_fault(kind, message)` when the line's health changes (see LineHealth), where an
    exception of `answer_errors` out of an exchange means an unreadable answer."""

    def __init__(
        self,
        url: str,
        framing: LineFraming,
        *,
        handshake: Handshake | None = None,
        on_change: ChangeHandler | None = None,
        log: EventLog | None = None,
        max_timeouts: int = 3,
        backoff_s: tuple[float, float] = (0.2, 2.0),
        on_fault: FaultHandler | None = None,
        answer_errors: tuple[type[Exception], ...] = (),
    ) -> None:
        self.url = url
        self.framing = framing
        self.arbiter = LineArbiter()
        self._handshake = handshake
        self._on_change = on_change
        self._log = log or EventLog("link")
        self._max_timeouts = max_timeouts
        self._backoff = backoff_s
        self._link: SerialLink | None = None
        self._lost = asyncio.Event()
        self._timeouts = 0
        self.reason = "not opened yet"
        self.health = LineHealth(framing, on_fault)
        self._answer_errors = answer_errors
        # Exchanges that failed ("timeout" / "garbled") and resynchronised, so far: a line
        # written behind one of them lost its answer in the resynchronisation.
        self.failures = 0
        self.last_failure: str | None = None

    @property
    def connected(self) -> bool:
        return self._link is not None and self._link.is_open

    async def run(self) -> None:
        """Keep the line up until cancelled."""
        delay = self._backoff[0]
        try:
            while True:
                try:
                    link = await SerialLink.open(self.url, self.framing)
                    link.on_round_trip = self.health.answered
                    try:
                        if self._handshake:
                            await self._handshake(link)
                    except BaseException:
                        await link.close()
                        raise
                except (SerialClosed, SerialTimeout, OSError, ValueError) as error:
                    self._set_reason(f"{error}")
                    self.health.failed("disconnected", f"{self.url}: {error}")
                    await asyncio.sleep(delay)
                    delay = min(delay * 2, self._backoff[1])
                    continue
                delay = self._backoff[0]
                self._link, self._timeouts = link, 0
                self._lost.clear()
                self._changed(True, f"connected to {self.url} at {self.framing}")
                await self._wait_lost(link)
                self._link = None
                await link.close()
                self._changed(False, self.reason)
        finally:
            if self._link is not None:
                await self._link.close()
                self._link = None

    async def _wait_lost(self, link: SerialLink) -> None:
        """Until an exchange declares the line lost or the port closes under us (unplugged
        between two exchanges: nobody is reading, so only the transport knows)."""
        lost = asyncio.ensure_future(self._lost.wait())
        closed = asyncio.ensure_future(link.wait_closed())
        try:
            await asyncio.wait({lost, closed}, return_when=asyncio.FIRST_COMPLETED)
        finally:
            lost.cancel()
            closed.cancel()
        if not self._lost.is_set():
            self.reason = f"{self.url} closed (device gone)"

    async def exchange(self, talk: Callable[[SerialLink], Awaitable[T]], *, poll: bool = False, stop: bool = False,
                       since: int | None = None, next_in_line: bool = False) -> T:
        """Run `talk(link)` with the line to itself: in the poll lane, the STOP lane (`stop`),
        or as a command (stoppable with `since`, see LineArbiter); `next_in_line` for one
        whose line `write_now` already wrote behind the holder's (it only reads). Raises
        NotConnected when the line is down (before or during the exchange), SerialTimeout
        when the device did not answer in time (after `max_timeouts` in a row the line is
        declared lost), and StoppedFirst when a STOP went first (nothing of `talk` was
        written after that)."""
        if not self.connected:
            raise NotConnected(self.reason)
        if stop:
            lane = self.arbiter.stop(next_in_line=next_in_line)
        elif poll:
            lane = self.arbiter.poll()
        else:
            lane = self.arbiter.command(since=since, next_in_line=next_in_line)
        async with lane:
            link = self._link
            if link is None or not link.is_open:
                raise NotConnected(self.reason)
            try:
                result = await talk(link)
            except SerialClosed as error:
                self.lose(f"line closed: {error}")
                raise NotConnected(self.reason) from None
            except SerialTimeout as error:
                self._timeouts += 1
                self.failures, self.last_failure = self.failures + 1, "timeout"
                self.health.failed("timeout", f"{self.url}: the device did not answer in time ({error})")
                if self._timeouts >= self._max_timeouts:
                    self.lose(f"{self.url}: no answer {self._timeouts} times in a row")
                await self._resynchronise(link)
                raise
            except self._answer_errors as error:
                self.failures, self.last_failure = self.failures + 1, "garbled"
                self.health.failed("garbled", f"{self.url}: unreadable answer ({error})")
                await self._resynchronise(link)
                raise
            self._timeouts = 0
            return result

    def write_now(self, data: bytes) -> None:
        """Write `data` at once, whoever holds the line: only for a device that takes lines
        back to back and answers them in order (the SSC-32), for a STOP or a move right
        behind the line of the exchange that holds the line and has written it. The caller
        then reads its answer in an exchange of its own (`next_in_line`). Raises
        NotConnected when the line is down."""
        link = self._link
        if link is None or not link.is_open:
            raise NotConnected(self.reason)
        try:
            link.write(data)
        except SerialClosed as error:
            self.lose(f"line closed: {error}")
            raise NotConnected(self.reason) from None

    async def _resynchronise(self, link: SerialLink) -> None:
        """With the line still held: let the rest of a late or garbled answer arrive and go,
        so the next exchange reads its own answer."""
        quiet = max(_RESYNC_QUIET_MIN_S, _RESYNC_QUIET_CHARS * self.framing.char_time_s)
        with contextlib.suppress(SerialClosed):
            await link.discard_until_quiet(quiet, _RESYNC_LIMIT_S)

    def lose(self, reason: str) -> None:
        """Declare the line lost (e.g. the device answers garbage); `run` reopens it."""
        if self._link is not None and not self._lost.is_set():
            self.reason = reason
            self._lost.set()

    def _set_reason(self, reason: str) -> None:
        if reason != self.reason:
            self._log.debug("link_down", url=self.url, reason=reason)
        self.reason = reason

    def _changed(self, connected: bool, reason: str) -> None:
        (self._log.info if connected else self._log.warning)(
            "connected" if connected else "disconnected", reason=reason
        )
        if not connected:
            self.health.failed("disconnected", reason)
        if self._on_change:
            self._on_change(connected, reason)
