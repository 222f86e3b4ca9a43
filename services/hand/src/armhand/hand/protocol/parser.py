"""Received bytes into replies, matched to the commands in flight."""

from __future__ import annotations

from collections import deque

from armhand.hand.protocol.commands import (
    TERMINATOR,
    Command,
    QueryMoving,
    QueryPulses,
    encode,
    expected_reply_length,
)
from armhand.hand.protocol.errors import RemoteProtocolError
from armhand.hand.protocol.replies import MovingReply, PulsesReply, Reply, VersionReply

__all__ = ["ReplyParser"]

MAX_VERSION_LENGTH = 64  # a VER reply longer than this without CR means we lost sync


class ReplyParser:
    """Turns received bytes into replies, in the order the commands were sent.

    Call `expect(command)` for every command written (commands without a reply are
    accepted and ignored, so the caller can pass everything it sends), then `feed(data)`
    with each chunk the port delivers; it returns the replies completed by that chunk.
    Bytes that arrive with no reply owed, or a `Q` answer that is neither `.` nor `+`,
    raise `RemoteProtocolError`; after that (or after a timeout) call `reset()` and
    discard the port's input to resynchronise.
    """

    def __init__(self) -> None:
        self._in_flight: deque[Command] = deque()
        self._buffer = bytearray()

    @property
    def pending(self) -> tuple[Command, ...]:
        """Commands whose reply has not been (completely) received yet."""
        return tuple(self._in_flight)

    @property
    def awaiting_reply(self) -> bool:
        return bool(self._in_flight)

    @property
    def buffered(self) -> bytes:
        """Bytes received that do not yet complete a reply."""
        return bytes(self._buffer)

    def expect(self, command: Command) -> None:
        """Record that `command` was sent, so its reply is parsed when it comes."""
        if expected_reply_length(command) != 0:
            self._in_flight.append(command)

    def send(self, command: Command) -> bytes:
        """`encode(command)` and `expect(command)` in one step; write the bytes returned."""
        data = encode(command)
        self.expect(command)
        return data

    def reset(self) -> None:
        """Forget every command in flight and every buffered byte."""
        self._in_flight.clear()
        self._buffer.clear()

    def feed(self, data: bytes) -> list[Reply]:
        self._buffer.extend(data)
        replies: list[Reply] = []
        while self._buffer:
            if not self._in_flight:
                junk = bytes(self._buffer)
                self._buffer.clear()
                raise RemoteProtocolError(f"unexpected bytes with no reply owed: {junk!r}")
            reply = self._take_reply(self._in_flight[0])
            if reply is None:
                break
            self._in_flight.popleft()
            replies.append(reply)
        return replies

    def _take_reply(self, command: Command) -> Reply | None:
        if isinstance(command, QueryMoving):
            byte = self._buffer[0]
            del self._buffer[0]
            if byte == ord("."):
                return MovingReply(False)
            if byte == ord("+"):
                return MovingReply(True)
            self._in_flight.popleft()
            raise RemoteProtocolError(f"Q answered {bytes([byte])!r}, expected b'.' or b'+'")
        if isinstance(command, QueryPulses):
            count = len(command.channels)
            if len(self._buffer) < count:
                return None
            values = self._buffer[:count]
            del self._buffer[:count]
            return PulsesReply({channel: value * 10
                                for channel, value in zip(command.channels, values, strict=True)})
        # QueryVersion: text up to CR
        end = self._buffer.find(TERMINATOR)
        if end < 0:
            if len(self._buffer) > MAX_VERSION_LENGTH:
                junk = bytes(self._buffer)
                self._in_flight.popleft()
                self._buffer.clear()
                raise RemoteProtocolError(f"VER reply without CR: {junk!r}")
            return None
        text = bytes(self._buffer[:end]).decode("ascii", errors="replace")
        del self._buffer[:end + 1]
        return VersionReply(text.strip())
