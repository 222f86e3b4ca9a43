"""One command at a time on the line, each CR-terminated answer matched to it (sans-I/O).

The CR1 answers every line with exactly one line and never speaks unasked, so the only
state a driver needs is the command in flight. `Conversation` holds it: `send()` gives the
bytes to write, `receive()` takes whatever the port returned and yields `Exchange`s
(command + reply + typed result) or `GarbledReply`s. The caller owns the port and the clock.
"""

from __future__ import annotations

from dataclasses import dataclass

from armhand.arm.protocol.command_base import Command
from armhand.arm.protocol.errors import RemoteProtocolError
from armhand.arm.protocol.replies import Reply, parse_reply
from armhand.arm.protocol.wire_format import MAX_LINE_BYTES, ROBOT_NUMBER, TERMINATOR

__all__ = ["Conversation", "ConversationBusy", "Exchange", "GarbledReply"]

# A controller line is at most 255 bytes; far more without a CR means we joined mid-stream
# or the line is noise. Then drop it rather than buffer forever.
_MAX_PENDING_BYTES = 4 * MAX_LINE_BYTES


class ConversationBusy(RuntimeError):
    """A command was sent while the previous one is still waiting for its answer."""


@dataclass(frozen=True)
class Exchange:
    """A command and the answer it got. `result` is the query's typed value (None if refused)."""

    command: Command
    reply: Reply
    result: object | None

    @property
    def ok(self) -> bool:
        return self.reply.ok


@dataclass(frozen=True)
class GarbledReply:
    """A line that could not be read as the answer to `command` (None: nothing was in flight)."""

    command: Command | None
    line: bytes
    reason: str


class Conversation:
    """The request/answer bookkeeping of one R-protocol link."""

    def __init__(self, robot: int = ROBOT_NUMBER) -> None:
        self.robot = robot
        self._in_flight: Command | None = None
        self._buffer = bytearray()

    @property
    def in_flight(self) -> Command | None:
        return self._in_flight

    @property
    def idle(self) -> bool:
        return self._in_flight is None

    def send(self, command: Command) -> bytes:
        """The bytes to write for `command`, which is now in flight until its answer arrives."""
        if self._in_flight is not None:
            raise ConversationBusy(f"{self._in_flight!r} is still waiting for its answer")
        data = command.encode(self.robot)
        self._in_flight = command
        return data

    def receive(self, data: bytes) -> list[Exchange | GarbledReply]:
        """Feed received bytes; returns the answers they complete, in order."""
        self._buffer.extend(data)
        events: list[Exchange | GarbledReply] = []
        while True:
            end = self._buffer.find(TERMINATOR)
            if end < 0:
                break
            line = bytes(self._buffer[: end + 1])
            del self._buffer[: end + 1]
            line = line.lstrip(b"\n")  # tolerate CR LF from adapters that add LF
            if line == TERMINATOR:
                continue
            events.append(self._match(line))
        if len(self._buffer) > _MAX_PENDING_BYTES:
            events.append(GarbledReply(self._in_flight, bytes(self._buffer), "line too long without CR"))
            self._buffer.clear()
            self._in_flight = None
        return events

    def _match(self, line: bytes) -> Exchange | GarbledReply:
        command, self._in_flight = self._in_flight, None
        if command is None:
            return GarbledReply(None, line, "answer with no command in flight")
        try:
            reply = parse_reply(line)
            return Exchange(command, reply, command.result(reply))
        except RemoteProtocolError as exc:
            return GarbledReply(command, line, str(exc))

    def abandon(self) -> Command | None:
        """Give up on the command in flight (its answer timed out) and drop partial input.

        A late answer to it would then arrive as the next command's; callers should wait
        for the line to go quiet and discard what came before sending again.
        """
        command, self._in_flight = self._in_flight, None
        self._buffer.clear()
        return command
