"""The SSC-32's serial line as the hand server uses it: the exchanges, each with its bytes
and its timeout.

The SSC-32 answers neither a move nor a STOP. A `Q` right behind either is the
controller's acknowledgement that it took the line, and says whether anything moves; so
every write that changes the servos ends with one, and an unanswered `Q` is a timeout.
Timeouts follow from the line: the bytes' wire time at the baud (three times over, the
pty and the USB adapter add their own latency) plus a margin for the board.

A poll is one exchange (see poll_request, poll_plan, poll_stream): at rest one QP and a
Q, written together (6 or 7 bytes); otherwise short QP lines for every servo and a Q, each
line handed to the port only when the previous one is nearly out on the wire; polled as
fast as the line allows, the next poll goes out right behind the one before within the
same exchange. The line is full duplex and the board reads while it answers, taking
lines back to back and answering them in order: so once the exchange holding the line
only waits for its answer, or is a poll still handing over its lines, a move or a STOP
is written right behind what was handed over at once (a poll is cut there: its other
lines and its Q never go out, nor any poll after it), and its writer reads its own
answer next (the arbiter's `next` lane), after that answer. One move at a time is
written behind the holder's (more in a burst queue in the arbiter as
usual, where a STOP drops them); a STOP is written behind whatever is written.

A STOP goes before any queued poll or move, and drops a move that waited for the line or
held it for a synchronised start (`busy`, nothing sent): the line's STOP lane (see
runtime.line_arbiter). A move already written behind the holder is on the wire: a STOP
goes after it, and stops it.

A move with `start_at` reserves its moment in `starts` (see start_window), so that no
poll is on the line then; it takes the line TAKE_AHEAD_S before its line must be written
and holds it until then, or, if a poll that began before the reservation still waits for
its answer, is written right behind that poll's lines at its moment."""

from __future__ import annotations

import asyncio
import math
import time
from collections.abc import Awaitable, Callable

from armhand.hand.protocol import (
    GroupMove,
    QueryMoving,
    QueryVersion,
    RemoteProtocolError,
    ReplyParser,
    StopServo,
    encode,
)
from armhand.hand.server.poll_request import PollRequest
from armhand.hand.server.poll_stream import Follow, OnReading, PollStream
from armhand.hand.server.start_window import StartWindow
from armhand.runtime import Refused
from armhand.runtime.device_link import ChangeHandler, DeviceLink, Handshake, NotConnected, StoppedFirst
from armhand.runtime.line_health import FaultHandler
from armhand.runtime.logs import EventLog
from armhand.runtime.serial_link import LineFraming, SerialLink, SerialTimeout
from armhand.runtime.sync_start import check_start_at, hold_until_send

__all__ = ["TAKE_AHEAD_S", "HandLine"]

# A poll's 17-byte answer from a board 100 times slower than its line (the "slow" fault)
# takes 0.15 s: that must read as slow, not as missing, even with a loaded machine's stalls.
_ANSWER_MARGIN_S = 0.3
_VERSION_MARGIN_S = 0.3
_LONGEST_VERSION_BYTES = 40
# The longest answer an exchange ahead of a line written behind can still owe (Q + 16 QP bytes).
_LONGEST_POLL_ANSWER = 17
# A synchronised move asks for the line this long before its line must be written: the
# line is free then (polls keep off), this covers the loop's timer lateness under load.
TAKE_AHEAD_S = 0.003


class HandLine:
    """`link` is the DeviceLink the skeleton keeps open; the handshake, the polls and the
    ops all talk through the exchanges here."""

    def __init__(self, port: str, framing: LineFraming, *, handshake: Handshake, on_change: ChangeHandler,
                 on_fault: FaultHandler, log: EventLog, answer_margin_s: float = _ANSWER_MARGIN_S) -> None:
        self.framing = framing
        self.answer_margin_s = answer_margin_s
        self.link = DeviceLink(port, framing, handshake=handshake, on_change=on_change, log=log, on_fault=on_fault,
                               answer_errors=(RemoteProtocolError,))
        self.starts = StartWindow()
        # The exchange holding the line has written its lines and waits for its answer.
        self._reading = False
        # Polls handed over piece by piece, back to back when wanted (a command written
        # behind cuts the one going out); also the estimate of the wire every write feeds.
        self.stream = PollStream(framing)
        # Lines written behind the holder's whose writers have not had the line yet (they
        # read their answers next, in the order written).
        self._behind = 0
        # Loop time of the latest move or STOP handed to the port: a poll asked before it
        # says nothing of it.
        self.command_written_at = -math.inf
        self._abandoned = 0  # reads given up (cancelled, e.g. at shutdown) so far

    @property
    def connected(self) -> bool:
        return self.link.connected

    def close(self) -> None:
        """Release the stream's timer (the poller's end)."""
        self.stream.close()

    @property
    def fault(self) -> str | None:
        return self.link.health.fault

    def require(self) -> None:
        """Refuse `not_ready` unless the line is up (before any byte of an op is prepared)."""
        if not self.link.connected:
            raise Refused("not_ready", f"the SSC-32 is not connected ({self.link.reason}); nothing was sent")

    def _answer_timeout(self, sent: int, expected: int) -> float:
        return self.answer_margin_s + 3 * self.framing.wire_time_s(sent + expected)

    # -- on a line already held (the handshake) --------------------------------------------

    async def version(self, link: SerialLink) -> str:
        link.discard_input()
        link.write(encode(QueryVersion()))
        timeout = _VERSION_MARGIN_S + self.framing.wire_time_s(_LONGEST_VERSION_BYTES)
        reply = await link.read_until(b"\r", timeout=timeout)
        return reply.decode("ascii", "replace").strip()

    async def query(self, link: SerialLink, request: PollRequest) -> tuple[bool | None, dict[int, int]]:
        """`request` alone (see poll_request) on a line already held: (moving, channel -> pulse)."""
        readings: list[tuple[bool | None, dict[int, int]]] = []
        link.discard_input()  # late bytes of an exchange that timed out are not this reply
        await self.stream.run(link, request, read=self._read_answer, timeout=self._answer_timeout,
                              on_reading=lambda _request, _at, moving, pulses: readings.append((moving, pulses)))
        return readings[0] if readings else (None, {})

    async def _read_answer(self, link: SerialLink, n: int, timeout: float) -> bytes:
        self._reading = True
        try:
            return await link.read_exactly(n, timeout=timeout)
        except asyncio.CancelledError:
            self._abandoned += 1  # its answer stays in the input, ahead of any line written behind
            raise
        finally:
            self._reading = False

    # -- exchanges of their own ---------------------------------------------------------------

    async def poll(self, first: PollRequest, on_reading: OnReading, follow: Follow | None = None) -> None:
        """State exchanges: `first`, and as long as `follow` gives more and no command waits,
        the next poll right behind each (see poll_stream); each reading to `on_reading`.
        Commands waiting for the line go first."""

        def more(at: float) -> PollRequest | None:
            arbiter = self.link.arbiter
            if follow is None or self._behind or arbiter.commands_waiting or arbiter.stop_pending:
                return None
            return follow(at)

        async def talk(link: SerialLink) -> None:
            link.discard_input()  # late bytes of an exchange that timed out are not this reply
            await self.stream.run(link, first, read=self._read_answer, timeout=self._answer_timeout,
                                  on_reading=on_reading, follow=more)

        await self.link.exchange(talk, poll=True)

    def _may_write_behind(self, *, stop: bool) -> bool:
        """A move goes right behind an exchange that only waits for its answer, or a poll
        still handing over its lines, if nothing else is behind it yet (moves in a burst
        queue, so that a STOP can still drop them); a STOP goes behind whatever is written."""
        if not self.link.connected:
            return False
        open_to_behind = self._reading or self.stream.writing is not None
        return open_to_behind or self._behind > 0 if stop else open_to_behind and self._behind == 0

    async def send_move(self, move: GroupMove, start_at: float | None = None) -> bool:
        """Write `move` (at `start_at`, holding the line until then) with its `Q`; whether the
        servos move now. Refused `not_ready` / `timeout` / `device_error` if the board did
        not take it, `busy` if a STOP asked for the line after this call and before the move
        went out."""
        check_start_at(start_at)
        arbiter = self.link.arbiter
        since = arbiter.stops  # the move is asked for now: a later STOP drops it
        parser = ReplyParser()
        move_line = encode(move)
        line = move_line + parser.send(QueryMoving())
        if start_at is not None:
            # The board starts the move when its CR arrives: that is what start_at times.
            return await self._send_at(line, parser, start_at, since, self.framing.wire_time_s(len(move_line)))
        if self._may_write_behind(stop=False) and not arbiter.commands_waiting and not arbiter.stop_pending:
            return await self._written_behind(line, parser, "move", stop=False)
        return await self._acknowledged(line, parser, "move", since=since)

    async def _send_at(self, line: bytes, parser: ReplyParser, start_at: float, since: int, wire_s: float) -> bool:
        """Keep polls off the line around the start; take the line just before the move's
        line (`wire_s` on the wire) must be written, hold it until then (a STOP meanwhile
        drops the move)."""
        loop = asyncio.get_running_loop()
        take_at = loop.time() + (start_at - time.time()) - wire_s - TAKE_AHEAD_S
        arbiter = self.link.arbiter

        async def before_write() -> None:
            await hold_until_send(arbiter, start_at, wire_s, since)

        with self.starts.reserve(take_at):
            try:
                await arbiter.wait_unless_stopped(take_at - loop.time(), since)
                if self._may_write_behind(stop=False):
                    # A poll that began before this start was reserved still owes its answer:
                    # go right behind its lines at the moment rather than after that answer.
                    await arbiter.wait_unless_stopped(take_at + TAKE_AHEAD_S - loop.time(), since)
                    if self._may_write_behind(stop=False) and not arbiter.commands_waiting:
                        return await self._written_behind(line, parser, "move", stop=False)
            except StoppedFirst:
                raise Refused("busy", "a stop came first: the move was dropped before it went out; nothing was "
                                      "sent (send it again to move)") from None
            return await self._acknowledged(line, parser, "move", before_write, since=since)

    async def send_stop(self, channels: tuple[int, ...]) -> bool:
        """`STOP` every channel with a `Q` behind, in the STOP lane (written right behind the
        exchange on the wire if that one only waits for its answer); whether anything still
        moves (it should not)."""
        parser = ReplyParser()
        line = b"".join(encode(StopServo(channel)) for channel in channels) + parser.send(QueryMoving())
        if self._may_write_behind(stop=True):
            return await self._written_behind(line, parser, "stop", stop=True)
        return await self._acknowledged(line, parser, "stop", stop=True)

    async def _written_behind(self, line: bytes, parser: ReplyParser, what: str, *, stop: bool) -> bool:
        """Write `line` now, behind the holder's, and read its `Q` answer right after the
        holder's answer."""
        self.stream.cut()
        try:
            self.link.write_now(line)
            self.stream.handed_over(len(line))
        except NotConnected as error:
            raise Refused("not_ready", f"the SSC-32 is not connected ({error}); nothing was sent") from None
        self._behind += 1
        self.command_written_at = asyncio.get_running_loop().time()
        ahead = (self.link.failures, self._abandoned)
        taken = False

        async def read(link: SerialLink) -> bool:
            nonlocal taken
            taken = True
            self._behind -= 1  # this writer holds the line now
            if (self.link.failures, self._abandoned) != ahead:  # ours is lost in what came ahead
                failed = self.link.failures != ahead[0]
                garbled = failed and self.link.last_failure == "garbled"
                ahead_was = "garbage" if garbled else "missing" if failed else "not read (given up)"
                raise Refused("device_error" if garbled else "timeout",
                              f"the SSC-32's answer ahead of the {what}'s was {ahead_was}; "
                              f"the {what} was written, whether the board took it is unknown")
            # Counted from here: the answers ahead of it are on the wire already.
            answer = await self._read_answer(link, 1, self._answer_timeout(len(line), 1 + _LONGEST_POLL_ANSWER))
            return parser.feed(answer)[0].moving

        try:
            return await self._exchange(read, what, stop=stop, next_in_line=True, written=True)
        finally:
            if not taken:  # never got the line (the link went down first)
                self._behind -= 1

    async def _acknowledged(self, line: bytes, parser: ReplyParser, what: str,
                            before_write: Callable[[], Awaitable[None]] | None = None, *,
                            since: int | None = None, stop: bool = False) -> bool:
        async def write(link: SerialLink) -> bool:
            if before_write is not None:
                await before_write()  # holding the line
            link.discard_input()  # late bytes of an exchange that timed out are not this reply
            self.stream.write(link, line)
            self.command_written_at = asyncio.get_running_loop().time()
            answer = await self._read_answer(link, 1, self._answer_timeout(len(line), 1))
            return parser.feed(answer)[0].moving

        return await self._exchange(write, what, since=since, stop=stop)

    async def _exchange(self, talk: Callable[[SerialLink], Awaitable[bool]], what: str, *,
                        since: int | None = None, stop: bool = False, next_in_line: bool = False,
                        written: bool = False) -> bool:
        """`talk` through the link, its failures as refusals that say whether anything was sent."""
        try:
            return await self.link.exchange(talk, since=since, stop=stop, next_in_line=next_in_line)
        except StoppedFirst:
            raise Refused("busy", f"a stop came first: the {what} was dropped before it went out; nothing was sent "
                                  "(send it again to move)") from None
        except NotConnected as error:
            if written:
                raise Refused("not_ready", f"the SSC-32 went away ({error}) after the {what} was written; whether "
                                           "it took it is unknown") from None
            raise Refused("not_ready", f"the SSC-32 is not connected ({error}); nothing was sent") from None
        except SerialTimeout:
            raise Refused("timeout", f"the SSC-32 did not acknowledge the {what} (no answer to Q)") from None
        except RemoteProtocolError as error:
            raise Refused("device_error",
                          f"the SSC-32 answered the {what}'s Q with garbage ({error}); check the line") from None
