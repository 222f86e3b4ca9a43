"""Polls on the hand's line: each handed to the port piece by piece (see poll_request), and,
when the state is wanted as fast as the line allows, the next poll right behind the last
piece of the one before, while that one's answer is still coming back.

The line is full duplex: a poll's answer comes back on the other direction while the next
request goes out, so back to back the out-going direction alone sets the pace (71 bytes
a full poll) rather than request plus answer plus the server's own turn (the poll after
it would otherwise wait for the answer, its processing and a loop turn). At most two
polls are in flight (one read, one going out): a slow board cannot make requests pile up.
Answers are read in order, each reading handed on at once (`on_reading`).

A command written behind (see line) cuts the poll going out and ends the stream once
what was handed over is read: its own reader is next. The stream follows with another
poll only when `follow` gives one (the poller's pacing, synchronised starts, commands
waiting all say no).

The pieces are timed with a precise timer (see precise_timer) from an estimate of the
wire: the bytes handed over leave back to back at the baud."""

from __future__ import annotations

import asyncio
import contextlib
from collections import deque
from collections.abc import Awaitable, Callable

from armhand.hand.precise_timer import PreciseTimer
from armhand.hand.server.poll_request import PollRequest
from armhand.runtime.serial_link import LineFraming, SerialClosed, SerialLink

__all__ = ["PIECE_LEAD_CHARS", "Follow", "OnReading", "PollStream"]

# A poll's next line is handed over this many character times before the one before it
# is out: the timer's lateness eats into this instead of leaving the wire idle, and a
# command arriving meanwhile finds at most this much more ahead of it.
PIECE_LEAD_CHARS = 2
_MAX_IN_FLIGHT = 2

Follow = Callable[[float], PollRequest | None]  # (when its first byte would go) -> the next poll, or None
OnReading = Callable[[PollRequest, float, bool | None, dict[int, int]], None]  # (request, asked at, moving, pulses)
Reader = Callable[[SerialLink, int, float], Awaitable[bytes]]  # (link, count, timeout) -> the answer


class PollStream:
    def __init__(self, framing: LineFraming) -> None:
        self.framing = framing
        self._timer = PreciseTimer()
        self.wire_free_at = 0.0  # when the bytes handed to the port so far are out (loop clock)
        self.writing: PollRequest | None = None  # the poll handing over its pieces
        self._in_flight: deque[tuple[PollRequest, float]] = deque()  # (request, asked at), in answer order
        self._waiter: asyncio.Future[None] | None = None  # the stream waiting for its head's last piece
        self._follow: Follow | None = None
        self._link: SerialLink | None = None
        self.followed = 0  # polls begun behind another (for tests and benchmarks)

    def close(self) -> None:
        self._timer.close()

    # -- the wire -----------------------------------------------------------------------------

    def handed_over(self, count: int) -> None:
        now = asyncio.get_running_loop().time()
        self.wire_free_at = max(now, self.wire_free_at) + self.framing.wire_time_s(count)

    def write(self, link: SerialLink, data: bytes) -> None:
        link.write(data)
        self.handed_over(len(data))

    # -- the stream ---------------------------------------------------------------------------

    async def run(self, link: SerialLink, first: PollRequest, *, read: Reader,
                  timeout: Callable[[int, int], float], on_reading: OnReading, follow: Follow | None = None) -> None:
        """Hand over `first` (and what `follow` adds) and read every answer, in order."""
        loop = asyncio.get_running_loop()
        self._link, self._follow = link, follow
        try:
            self._begin(first, loop.time())
            while self._in_flight:
                request, asked_at = self._in_flight[0]
                if not request.done:
                    self._waiter = loop.create_future()
                    await self._waiter
                answer = await read(link, request.answer_length, timeout(request.sent_bytes, request.answer_length))
                self._in_flight.popleft()
                if request.answer_length:
                    on_reading(request, asked_at, *request.read(answer))
                self._maybe_follow()
        finally:
            self._timer.cancel()
            self.writing = self._waiter = self._follow = self._link = None
            self._in_flight.clear()

    def cut(self) -> None:
        """A command goes right behind what was handed over: no more of the poll going out,
        and no poll after it."""
        self._follow = None
        request = self.writing
        if request is not None:
            request.cut_short()
            self._timer.cancel()
            self._finished()

    def _begin(self, request: PollRequest, asked_at: float) -> None:
        self._in_flight.append((request, asked_at))
        self.writing = request
        self._hand_over(request)

    def _hand_over(self, request: PollRequest) -> None:
        if request.done or self._link is None:  # cut since this timer was set
            return
        try:
            self.write(self._link, request.next_piece())
        except BaseException:
            request.cut_short()  # the link went away: the stream reads (and fails) now
            self._finished()
            raise
        if request.done:
            self._finished()
            self._maybe_follow()
            return
        due = self.wire_free_at - PIECE_LEAD_CHARS * self.framing.char_time_s
        self._timer.call_at(due, self._next_piece, request)

    def _next_piece(self, request: PollRequest) -> None:
        # A timer callback: a closed port must not escape into the loop. The poll was cut
        # and the stream, reading now, meets the closed link and reports it.
        with contextlib.suppress(SerialClosed):
            self._hand_over(request)

    def _finished(self) -> None:
        self.writing = None
        if self._waiter is not None and not self._waiter.done():
            self._waiter.set_result(None)

    def _maybe_follow(self) -> None:
        if self._follow is None or self.writing is not None or len(self._in_flight) >= _MAX_IN_FLIGHT:
            return
        loop = asyncio.get_running_loop()
        due = max(loop.time(), self.wire_free_at - PIECE_LEAD_CHARS * self.framing.char_time_s)
        request = self._follow(due)
        if request is None:
            return
        self.followed += 1
        self._in_flight.append((request, due))
        self.writing = request
        if due <= loop.time():
            self._hand_over(request)
        else:
            self._timer.call_at(due, self._next_piece, request)
