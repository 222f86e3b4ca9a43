"""The CR1's serial line as the arm server uses it: one R-protocol command in flight, every
answer matched to its command, timed and numbered.

`ControllerLine.ask(command)` takes the line through `DeviceLink` (STOPs before commands
before polls: `stop` for the STOP lane), writes the command's bytes and reads its one
answer. Each answer carries a serial number in line order: since the controller handles
one line at a time, any answer with a larger number was produced after the command with
the smaller one, which is how the server tells a stale DSTATE from one that already
reflects a move it just started.

Timeouts follow from the line: the request's and the longest answer's wire time at the
configured baud, plus a margin for the controller to think. While the arm moves, the
manual asks for >= 100 ms between messages; the line keeps that spacing,
measured start to start, whenever `moving()` says a move runs. A STOP keeps it too (one the
controller drops for coming too soon is worse than one 100 ms late), but nothing else waits
it out in front of a STOP: an exchange holding the line for the spacing steps aside for it.
"""

from __future__ import annotations

import asyncio
import functools
import math
from collections import deque
from collections.abc import Awaitable, Callable, Sequence
from dataclasses import dataclass

from armhand.arm.protocol import (
    Command,
    Conversation,
    Exchange,
    GarbledReply,
    QueryErrorMessage,
    RemoteProtocolError,
    Reply,
)
from armhand.arm.protocol.wire_format import MAX_LINE_BYTES
from armhand.runtime.device_link import ChangeHandler, DeviceLink, Handshake, StoppedFirst
from armhand.runtime.line_health import FaultHandler
from armhand.runtime.logs import EventLog
from armhand.runtime.serial_link import LineFraming, SerialLink
from armhand.runtime.sync_start import hold_until_send

__all__ = ["Answer", "ControllerLine", "GarbledAnswer"]

# No controller line is longer than 255 bytes: the slowest answer the line can carry.
LONGEST_ANSWER_BYTES = MAX_LINE_BYTES
DEFAULT_ANSWER_MARGIN_S = 0.5
DEFAULT_MOVE_GAP_S = 0.1
# This many unreadable answers in a row mean we talk to something that is not a CR1 (or
# at the wrong baud): the line is declared lost and reopened.
_MAX_GARBLED_IN_A_ROW = 3
# How an exchange holding the line waits out the spacing: seconds -> whether they all passed.
Hold = Callable[[float], Awaitable[bool]]


class GarbledAnswer(RemoteProtocolError):
    """The controller's answer could not be read as the answer to our command."""


@dataclass(frozen=True)
class Answer:
    """A command, the controller's answer and when it all happened (event-loop clock)."""

    command: Command
    reply: Reply
    result: object | None
    serial: int  # position on the line: larger = later
    sent_at: float  # the request was handed to the port
    evaluated_at: float  # the controller had the whole line (sent_at + its wire time)
    received_at: float  # the answer's CR arrived

    @property
    def ok(self) -> bool:
        return self.reply.ok

    @property
    def text(self) -> str:
        """The request as the controller saw it, without robot/slot: `EXECMOV P1`."""
        return self.command.body()


class ControllerLine:
    """The DeviceLink to the CR1 plus the request/answer bookkeeping of the R-protocol."""

    def __init__(self, port: str, framing: LineFraming, *, handshake: Handshake | None = None,
                 on_change: ChangeHandler | None = None, log: EventLog | None = None,
                 answer_margin_s: float = DEFAULT_ANSWER_MARGIN_S, move_gap_s: float = DEFAULT_MOVE_GAP_S,
                 moving: Callable[[], bool] = lambda: False, on_fault: FaultHandler | None = None) -> None:
        self.framing = framing
        self.link = DeviceLink(port, framing, handshake=handshake, on_change=on_change, log=log, on_fault=on_fault,
                               answer_errors=(GarbledAnswer,))
        self.answer_margin_s = answer_margin_s
        self.move_gap_s = move_gap_s
        self.moving = moving
        self.serial = 0
        self._conversation = Conversation()
        self._last_sent_at = -math.inf
        self._garbled_in_a_row = 0
        self._error_texts: dict[int, str] = {}
        self._log = log or EventLog("arm.line")
        self.recent_answers: deque[Answer] = deque(maxlen=8)  # for diagnostics and benchmarks

    @property
    def last_answer(self) -> Answer | None:
        return self.recent_answers[-1] if self.recent_answers else None

    @property
    def connected(self) -> bool:
        return self.link.connected

    @property
    def reason(self) -> str:
        return self.link.reason

    @property
    def stops(self) -> int:
        """STOPs that asked for the line so far: a move admitted at this count is dropped by
        any later one (see ask_in_turn's `since`)."""
        return self.link.arbiter.stops

    def timeout_for(self, request: bytes) -> float:
        return self.framing.wire_time_s(len(request) + LONGEST_ANSWER_BYTES) + self.answer_margin_s

    # -- pacing -----------------------------------------------------------------------------

    def gap_remaining_s(self) -> float:
        if self.move_gap_s <= 0 or not self.moving():
            return 0.0
        return max(0.0, self._last_sent_at + self.move_gap_s - asyncio.get_running_loop().time())

    async def wait_gap(self, hold: Hold | None = None) -> None:
        """Sleep out the spacing the manual asks for while a move runs. The poller calls it
        before it asks for the line, so a command may go first meanwhile; `talk` calls it
        again with the line held, through `hold` (the arbiter's pause: a STOP interrupts it)."""
        while (remaining := self.gap_remaining_s()) > 0:
            if hold is None:
                await asyncio.sleep(remaining)
            else:
                await hold(remaining)  # returns early after stepping aside for a STOP: measure again

    # -- one request, one answer ------------------------------------------------------------

    async def talk(self, link: SerialLink, command: Command, hold: Hold | None = None) -> Answer:
        """Write `command` on `link` and read its answer. The caller holds the line (inside
        DeviceLink.exchange, or in the handshake before the link counts as connected);
        `hold` is how it waits out the spacing with the line held (plain sleep if None)."""
        await self.wait_gap(hold)
        # The CR1 never speaks unasked: whatever is buffered now is a late answer to a
        # command that timed out, and must not be taken for this command's answer.
        stale = link.discard_input()
        if stale:
            self._log.debug("discarded_stale_input", data=stale[:80])
        loop = asyncio.get_running_loop()
        data = self._conversation.send(command)
        self.serial += 1
        serial = self.serial
        sent_at = self._last_sent_at = loop.time()
        deadline = sent_at + self.timeout_for(data)
        try:
            link.write(data)
            events: list = []
            while not events:  # an empty line (a lone CR) yields nothing: keep reading
                raw = await link.read_until(b"\r", timeout=max(0.0, deadline - loop.time()))
                events = self._conversation.receive(raw)
        except BaseException:
            self._conversation.abandon()
            raise
        received_at = loop.time()
        event = events[0]
        if isinstance(event, GarbledReply):
            self._garbled_in_a_row += 1
            if self._garbled_in_a_row >= _MAX_GARBLED_IN_A_ROW:
                self.link.lose(f"{self._garbled_in_a_row} unreadable answers in a row (last {event.line!r})")
            raise GarbledAnswer(f"unreadable answer to {command.body()}: {event.line!r} ({event.reason})")
        self._garbled_in_a_row = 0
        assert isinstance(event, Exchange)
        answer = Answer(event.command, event.reply, event.result, serial, sent_at,
                        sent_at + self.framing.wire_time_s(len(data)), received_at)
        self.recent_answers.append(answer)
        return answer

    async def ask(self, command: Command, *, poll: bool = False, since: int | None = None) -> Answer:
        """One command with the line to itself (stoppable with `since`: see ask_in_turn).
        Raises NotConnected, SerialTimeout, GarbledAnswer or StoppedFirst; a controller
        refusal is an Answer whose `ok` is False."""
        if since is not None:
            return (await self.ask_in_turn([command], since=since))[0]
        return await self.link.exchange(lambda link: self.talk(link, command, self._hold()), poll=poll)

    async def poll(self, command: Command, still_wanted: Callable[[], bool]) -> Answer | None:
        """A poll (after every command waiting), or None without a byte written if, once it
        has the line, `still_wanted()` says no: a command that went first (a move, its
        variable) can change what the poller should ask, and when."""

        async def exchange(link: SerialLink) -> Answer | None:
            if not still_wanted():
                return None
            return await self.talk(link, command, self._hold())

        return await self.link.exchange(exchange, poll=True)

    async def stop(self, command: Command) -> Answer:
        """`command` (the STOP) in the STOP lane: after the exchange on the wire now, before
        anything else waiting; it drops every move waiting for the line or holding it."""
        return await self.link.exchange(lambda link: self.talk(link, command), stop=True)

    async def ask_in_turn(self, commands: Sequence[Command], *, start_at: float | None = None,
                          since: int | None = None) -> list[Answer]:
        """Several commands back to back without a poll between them (a temporary variable
        and the move that uses it); stops after the first refusal. With `start_at` (UNIX
        time) the line is held so that the last command's CR reaches the controller then.
        A STOP asking for the line meanwhile goes between two of the commands.

        A move passes `since`, the `stops` count when it was admitted: a STOP asking for the
        line after that, before the last command is written, goes first and this raises
        StoppedFirst with the answers so far (nothing more is written)."""
        arbiter = self.link.arbiter
        hold = self._hold(since)

        async def conversation(link: SerialLink) -> list[Answer]:
            answers: list[Answer] = []
            try:
                for i, command in enumerate(commands):
                    if since is not None:
                        arbiter.check(since)
                    elif i > 0:
                        await arbiter.pause(0.0)  # a STOP waiting goes between two lines
                    if start_at is not None and i == len(commands) - 1:
                        await hold_until_send(arbiter, start_at, self.framing.wire_time_s(len(command.encode())),
                                              since)
                    answer = await self.talk(link, command, hold)
                    answers.append(answer)
                    if not answer.ok:
                        break
            except StoppedFirst:
                raise StoppedFirst(answers) from None
            return answers

        return await self.link.exchange(conversation, since=since)

    def _hold(self, since: int | None = None) -> Hold:
        return functools.partial(self.link.arbiter.pause, since=since)

    async def error_text(self, no: int) -> str:
        """The controller's text for an error number (ERRORMES, asked once per number)."""
        if no in self._error_texts:
            return self._error_texts[no]
        try:
            answer = await self.ask(QueryErrorMessage(no))
        except Exception as error:  # the text is a courtesy: never fail a reply for it
            self._log.debug("errormes_failed", no=no, error=str(error))
            return ""
        text = answer.result.text if answer.ok and answer.result is not None else ""
        if answer.ok:
            self._error_texts[no] = text
        return text

    async def run(self) -> None:
        await self.link.run()
