"""The SSC-32's serial line as the hand server uses it: the exchanges, each with its bytes
and its timeout.

The SSC-32 answers neither a move nor a STOP. A `Q` right behind either is the
controller's acknowledgement that it took the line, and says whether anything moves; so
every write that changes the servos ends with one, and an unanswered `Q` is a timeout.
Timeouts follow from the line: the bytes' wire time at the baud (three times over, the
pty and the USB adapter add their own latency) plus a margin for the board.

A STOP goes before any queued poll or move, and drops a move that waited for the line or
held it for a synchronised start (`busy`, nothing sent): the line's STOP lane (see
runtime.line_arbiter). The board takes lines back to back and answers them in order, so a
STOP need not wait for the answer of the exchange on the wire: once that exchange has
written its line, the STOP is written right behind it, and reads its own `Q` answer when
that exchange has read its answer."""

from __future__ import annotations

from collections.abc import Awaitable, Callable

from armhand.hand.protocol import (
    GroupMove,
    QueryMoving,
    QueryPulses,
    QueryVersion,
    RemoteProtocolError,
    ReplyParser,
    StopServo,
    encode,
)
from armhand.runtime import Refused
from armhand.runtime.device_link import ChangeHandler, DeviceLink, Handshake, NotConnected, StoppedFirst
from armhand.runtime.line_health import FaultHandler
from armhand.runtime.logs import EventLog
from armhand.runtime.serial_link import LineFraming, SerialLink, SerialTimeout
from armhand.runtime.sync_start import check_start_at, hold_until_send

__all__ = ["HandLine"]

_ANSWER_MARGIN_S = 0.2
_VERSION_MARGIN_S = 0.3
_LONGEST_VERSION_BYTES = 40
# The longest answer an exchange ahead of a STOP can still be sending (Q + 16 QP bytes).
_LONGEST_POLL_ANSWER = 17


class HandLine:
    """`link` is the DeviceLink the skeleton keeps open; the handshake, the polls and the
    ops all talk through the exchanges here."""

    def __init__(self, port: str, framing: LineFraming, *, handshake: Handshake, on_change: ChangeHandler,
                 on_fault: FaultHandler, log: EventLog, answer_margin_s: float = _ANSWER_MARGIN_S) -> None:
        self.framing = framing
        self.answer_margin_s = answer_margin_s
        self.link = DeviceLink(port, framing, handshake=handshake, on_change=on_change, log=log, on_fault=on_fault,
                               answer_errors=(RemoteProtocolError,))
        # An exchange has written its line and waits for its answer: a STOP may go right behind it.
        self._answer_pending = False

    @property
    def connected(self) -> bool:
        return self.link.connected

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

    async def query(self, link: SerialLink, channels: tuple[int, ...],
                    with_moving: bool = True) -> tuple[bool | None, dict[int, int]]:
        """`Q` (if `with_moving`) and `QP` for `channels`: (moving or None, channel -> pulse)."""
        parser = ReplyParser()
        request = (parser.send(QueryMoving()) if with_moving else b"") + parser.send(QueryPulses(channels))
        link.discard_input()  # late bytes of an exchange that timed out are not this reply
        link.write(request)
        expected = len(channels) + (1 if with_moving else 0)
        answer = await self._read_answer(link, expected, self._answer_timeout(len(request), expected))
        replies = parser.feed(answer)
        moving = replies[0].moving if with_moving else None
        return moving, dict(replies[-1].pulses)

    async def _read_answer(self, link: SerialLink, n: int, timeout: float) -> bytes:
        self._answer_pending = True
        try:
            return await link.read_exactly(n, timeout=timeout)
        finally:
            self._answer_pending = False

    # -- exchanges of their own ---------------------------------------------------------------

    async def poll(self, channels: tuple[int, ...], with_moving: bool) -> tuple[bool | None, dict[int, int]]:
        """One short state exchange; commands waiting for the line go first."""

        async def talk(link: SerialLink) -> tuple[bool | None, dict[int, int]]:
            return await self.query(link, channels, with_moving)

        return await self.link.exchange(talk, poll=True)

    async def send_move(self, move: GroupMove, start_at: float | None = None) -> bool:
        """Write `move` (at `start_at`, holding the line until then) with its `Q`; whether the
        servos move now. Refused `not_ready` / `timeout` / `device_error` if the board did
        not take it, `busy` if a STOP asked for the line after this call and before the move
        went out."""
        check_start_at(start_at)
        since = self.link.arbiter.stops  # the move is asked for now: a later STOP drops it
        move_line = encode(move)

        async def before_write() -> None:
            await hold_until_send(self.link.arbiter, start_at, self.framing.wire_time_s(len(move_line)), since)

        return await self._write_acknowledged(move_line, "move", before_write, since=since)

    async def send_stop(self, channels: tuple[int, ...]) -> bool:
        """`STOP` every channel with a `Q` behind, in the STOP lane (written right behind the
        exchange on the wire if that one only waits for its answer); whether anything still
        moves (it should not)."""
        parser = ReplyParser()
        line = b"".join(encode(StopServo(channel)) for channel in channels) + parser.send(QueryMoving())
        # Another STOP already waiting reads the next answer it finds: then this one queues.
        behind = self._answer_pending and self.link.connected and not self.link.arbiter.waiting("stop")
        if behind:
            try:
                self.link.write_now(line)
            except NotConnected as error:
                raise Refused("not_ready", f"the SSC-32 is not connected ({error}); nothing was sent") from None

        async def acknowledged(link: SerialLink) -> bool:
            if not behind:
                link.discard_input()  # late bytes of an exchange that timed out are not this reply
                link.write(line)
            # Counted from the line's own write: the answer ahead of it is on the wire already.
            answer = await self._read_answer(link, 1, self._answer_timeout(len(line), 1 + _LONGEST_POLL_ANSWER))
            return parser.feed(answer)[0].moving

        return await self._exchange(acknowledged, "stop", stop=True, written=behind)

    async def _write_acknowledged(self, data: bytes, what: str,
                                  before_write: Callable[[], Awaitable[None]] | None = None, *,
                                  since: int | None = None) -> bool:
        parser = ReplyParser()
        line = data + parser.send(QueryMoving())

        async def write(link: SerialLink) -> bool:
            if before_write is not None:
                await before_write()  # holding the line
            link.discard_input()  # late bytes of an exchange that timed out are not this reply
            link.write(line)
            answer = await self._read_answer(link, 1, self._answer_timeout(len(line), 1))
            return parser.feed(answer)[0].moving

        return await self._exchange(write, what, since=since)

    async def _exchange(self, talk: Callable[[SerialLink], Awaitable[bool]], what: str, *,
                        since: int | None = None, stop: bool = False, written: bool = False) -> bool:
        """`talk` through the link, its failures as refusals that say whether anything was sent."""
        try:
            return await self.link.exchange(talk, since=since, stop=stop)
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
