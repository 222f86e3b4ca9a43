"""When the bytes the driver wrote reach the simulated SSC-32, line by line.

A pty hands over at once what the driver wrote; a real line carries one character per
character time (8N1 at 115200: 86.8 us). The board acts on a command when its CR has
arrived, so the simulator needs one moment per line, not one per byte: `arrive` splits
what the pty delivered at the CRs and says when each piece's last byte would have
crossed a real line, back to back behind what is still on the way. The board's answers
leave on the other direction meanwhile (full duplex), so a command line arriving while
an answer is going out is read and executed on time.

Sans-I/O: the caller passes the clock and schedules the pieces."""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["IncomingWire", "LineStart"]

CR = 0x0D


@dataclass(frozen=True)
class LineStart:
    """A line's first character started on the wire at `at` (the clock passed in); `first`
    is that character."""

    at: float
    first: int


class IncomingWire:
    def __init__(self, char_time_s: float) -> None:
        self.char_time_s = char_time_s
        self._free_at = 0.0  # when the last byte handed over so far has fully arrived
        self._in_line = False  # the last byte handed over did not end a line

    def arrive(self, data: bytes, now: float) -> tuple[list[tuple[float, bytes]], list[LineStart]]:
        """`data` written by the driver, seen at `now`: the pieces to hand to the board, each
        with the time its last byte arrives (a piece ends with a CR, except perhaps the
        last), and where each line that begins in `data` started."""
        head = max(now, self._free_at)
        char = self.char_time_s
        pieces: list[tuple[float, bytes]] = []
        starts: list[LineStart] = []
        begin = 0
        while begin < len(data):
            if not self._in_line:
                starts.append(LineStart(head + begin * char, data[begin]))
            end = data.find(CR, begin)
            end = len(data) if end < 0 else end + 1
            self._in_line = data[end - 1] != CR
            # The small epsilon keeps float error from handing a byte over before its time.
            pieces.append((head + end * char + 1e-9, data[begin:end]))
            begin = end
        self._free_at = head + len(data) * char
        return pieces, starts
