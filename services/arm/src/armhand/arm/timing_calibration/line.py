"""The CR1's serial line held by the calibration alone, every answer with its timing.

The fit needs to know when the controller evaluated each query (the moment the whole line
had reached it: the write plus the line's wire time), and to ask at chosen moments; so the
calibration talks to the controller itself instead of through the arm server, and needs the
port to itself: `others_using` finds any other process that has the port open (the arm
server, a terminal program), and the port is opened with an exclusive lock.
"""

from __future__ import annotations

import asyncio
import os
from dataclasses import dataclass

from armhand.arm.protocol import Command, Conversation, Exchange, GarbledReply
from armhand.runtime.serial_link import LineFraming, SerialLink

__all__ = ["CR1_LINE", "MOVE_GAP_S", "CalibrationLine", "LineError", "TimedAnswer", "others_using"]

CR1_LINE = LineFraming.parse(9600, "8E2")
# The manual asks for >= 100 ms between messages while a move runs (start to start).
MOVE_GAP_S = 0.1
# Beyond the wire time of a query and a 255-byte answer: the controller's own delay.
_ANSWER_MARGIN_S = 1.0


class LineError(RuntimeError):
    """The controller did not answer, or answered something unreadable."""


@dataclass(frozen=True)
class TimedAnswer:
    """An answer and when: the controller evaluated the line at ``evaluated_at`` at the
    earliest and ``evaluated_at + slack`` at the latest (``slack``: how much longer this
    round trip took than the quickest of its kind on this line, beyond both lines' wire
    times: a controller, or a computer, that was busy for a moment)."""

    exchange: Exchange
    sent_at: float  # the line was handed to the port (event-loop clock)
    evaluated_at: float  # the controller had the whole line
    received_at: float  # the answer's CR arrived
    slack: float = 0.0

    @property
    def ok(self) -> bool:
        return self.exchange.ok

    @property
    def result(self) -> object | None:
        return self.exchange.result

    @property
    def text(self) -> str:
        return self.exchange.reply.raw.decode("latin-1").rstrip("\r")


def others_using(port: str) -> list[tuple[int, str]]:
    """(pid, command line) of every other process that has ``port`` open (Linux /proc; what
    this user may see: root sees all). The device end of a pseudo-terminal (a simulator,
    which holds its pty's master) does not count."""
    try:
        target = os.path.realpath(port)
    except OSError:
        return []
    pty_index = target.removeprefix("/dev/pts/") if target.startswith("/dev/pts/") else None
    found = []
    for entry in os.listdir("/proc") if os.path.isdir("/proc") else []:
        if not entry.isdigit() or int(entry) == os.getpid():
            continue
        fd_dir = f"/proc/{entry}/fd"
        try:
            links = {fd: os.readlink(f"{fd_dir}/{fd}") for fd in os.listdir(fd_dir)}
        except OSError:
            continue
        if target not in links.values() or _holds_master(entry, links, pty_index):
            continue
        try:
            with open(f"/proc/{entry}/cmdline", "rb") as f:
                command = f.read().replace(b"\0", b" ").decode("utf-8", "replace").strip()
        except OSError:
            command = "?"
        found.append((int(entry), command))
    return found


def _holds_master(pid: str, links: dict[str, str], pty_index: str | None) -> bool:
    if pty_index is None:
        return False
    for fd, link in links.items():
        if link != "/dev/ptmx":
            continue
        try:
            with open(f"/proc/{pid}/fdinfo/{fd}", encoding="ascii", errors="replace") as f:
                if any(line.split() == ["tty-index:", pty_index] for line in f):
                    return True
        except OSError:
            continue
    return False


class CalibrationLine:
    """One command at a time; while `moving` is set, messages start >= MOVE_GAP_S apart."""

    def __init__(self, link: SerialLink, framing: LineFraming = CR1_LINE) -> None:
        self.link = link
        self.framing = framing
        self.moving = False
        self._conversation = Conversation()
        self._last_sent_at = -1e9
        self._loop = asyncio.get_running_loop()
        # Least round trip beyond the wire times seen so far, per kind of command (a move's
        # EXEC may take the controller longer than a query, every time).
        self._quickest: dict[type, float] = {}

    @classmethod
    async def open(cls, port: str, framing: LineFraming = CR1_LINE) -> CalibrationLine:
        link = await SerialLink.open(port, framing, exclusive=True)
        return cls(link, framing)

    async def close(self) -> None:
        await self.link.close()

    def now(self) -> float:
        return self._loop.time()

    def wire_time(self, command: Command) -> float:
        return self.framing.wire_time_s(len(command.encode()))

    async def ask(self, command: Command, *, evaluate_at: float | None = None) -> TimedAnswer:
        """Send ``command`` (so that the controller has it at ``evaluate_at``, or as soon as
        the gap rule allows) and wait for its answer."""
        data = self._conversation.send(command)
        try:
            earliest = self._last_sent_at + MOVE_GAP_S if self.moving else self.now()
            send_at = max(earliest, evaluate_at - self.framing.wire_time_s(len(data))) if evaluate_at else earliest
            delay = send_at - self.now()
            if delay > 0:
                await asyncio.sleep(delay)
            sent_at = self._last_sent_at = self.now()
            self.link.write(data)
            timeout = self.framing.wire_time_s(len(data) + 255) + _ANSWER_MARGIN_S
            try:
                raw = await self.link.read_until(b"\r", timeout=timeout)
            except TimeoutError:
                raise LineError(f"no answer to {data!r} within {timeout:.1f} s: is a CR1 on this port, "
                                "in MODE AUTO (Ext.), at 9600 8E2?") from None
            received_at = self.now()
            events = self._conversation.receive(raw)
        except BaseException:
            self._conversation = Conversation()  # nothing left in flight after a failure
            raise
        answer = next((e for e in events if isinstance(e, Exchange | GarbledReply)), None)
        if not isinstance(answer, Exchange):
            reason = answer.reason if isinstance(answer, GarbledReply) else "no answer line"
            raise LineError(f"unreadable answer to {data!r}: {raw!r} ({reason})")
        beyond_wire = received_at - sent_at - self.framing.wire_time_s(len(data) + len(raw))
        quickest = self._quickest[type(command)] = min(self._quickest.get(type(command), beyond_wire), beyond_wire)
        return TimedAnswer(answer, sent_at, sent_at + self.framing.wire_time_s(len(data)), received_at,
                           beyond_wire - quickest)
