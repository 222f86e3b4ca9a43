"""One poll's request to the SSC-32 and its answer, as the line writes it: in pieces.

Sans-I/O: the bytes of each piece, which of them went out, what the answer must hold
and what it says. The poll stream (see poll_stream) hands the pieces over and times them.

Why pieces: a pty (or a USB adapter) cannot take back bytes once handed over, so a move
or a STOP can only overtake what has not been handed over yet. A full poll (QP for the 16
hand servos and a Q) is 64 bytes, 5.6 ms at 115200; written at once, a move arriving just
after it waited behind all of it. Here the QP part is split into short whole lines
(`PER_LINE` channels each, one answer byte per channel) and each line is handed over
only when the previous one is nearly out on the wire. A command arriving meanwhile goes
right behind the lines already handed over: the poll is `cut`, its remaining lines and
its Q never go out, and its answer is one byte per channel asked so far. Whole lines
(rather than QP tokens of one line closed with a CR when cut) also let each line's answer
come back while the next line goes out (the line is full duplex), so the whole poll takes
less time than one long line whose answer starts only after its CR.

A light poll is one QP line for one channel and the Q, handed over at once (6 or 7 bytes): the
poll for a hand at rest (see poll_plan)."""

from __future__ import annotations

from armhand.hand.protocol import QueryMoving, QueryPulses, RemoteProtocolError, encode

__all__ = ["PER_LINE", "PollRequest", "poll_cycle_chars"]

# Channels per QP line of a full poll: 2 puts at most 9 bytes (0.8 ms at 115200) ahead of
# a command that arrives while the poll goes out, for one more timer wake-up per line.
PER_LINE = 2
_Q = encode(QueryMoving())


class PollRequest:
    """The pieces of one poll for `channels` (QP lines of `per_line` channels, then Q, the
    Q sent with the last line) and the bookkeeping of which went out."""

    __slots__ = ("_groups", "_lines", "_sent", "cut", "q_sent")

    def __init__(self, lines: tuple[bytes, ...], groups: tuple[tuple[int, ...], ...]) -> None:
        self._lines = lines
        self._groups = groups
        self._sent = 0  # lines handed over so far
        self.q_sent = False
        self.cut = False  # a command went behind the lines handed over: no more of this poll

    @classmethod
    def for_channels(cls, channels: tuple[int, ...], per_line: int = PER_LINE) -> PollRequest:
        groups = tuple(channels[i:i + per_line] for i in range(0, len(channels), per_line))
        return cls(tuple(encode(QueryPulses(group)) for group in groups), groups)

    def fresh(self) -> PollRequest:
        """The same request, nothing sent yet (the encoded lines are shared)."""
        return PollRequest(self._lines, self._groups)

    @property
    def pieces(self) -> int:
        return len(self._lines)

    def next_piece(self) -> bytes:
        """The next piece to hand over (the last QP line carries the Q behind it)."""
        if self.done:
            raise RuntimeError("nothing left of this poll to send")
        line = self._lines[self._sent]
        self._sent += 1
        if self._sent == len(self._lines):
            self.q_sent = True
            return line + _Q
        return line

    def cut_short(self) -> None:
        """No more pieces: a command goes behind what was handed over."""
        self.cut = True

    @property
    def done(self) -> bool:
        """Everything that will go out has been handed over."""
        return self.cut or self._sent == len(self._lines)

    @property
    def asked(self) -> tuple[int, ...]:
        """The channels whose QP went out, in answer order."""
        return tuple(channel for group in self._groups[:self._sent] for channel in group)

    @property
    def answer_length(self) -> int:
        """Bytes the board answers to what went out: one per channel asked, one for Q."""
        return sum(len(group) for group in self._groups[:self._sent]) + self.q_sent

    @property
    def total_bytes(self) -> int:
        """Bytes of the whole request, if nothing cuts it."""
        return sum(len(line) for line in self._lines) + len(_Q)

    @property
    def sent_bytes(self) -> int:
        return sum(len(line) for line in self._lines[:self._sent]) + (len(_Q) if self.q_sent else 0)

    def read(self, answer: bytes) -> tuple[bool | None, dict[int, int]]:
        """(moving, channel -> pulse) from the answer; moving is None when the Q never went
        out (cut before its line). Raises RemoteProtocolError for a Q answer that is not
        '.' or '+'."""
        asked = self.asked
        pulses = {channel: value * 10 for channel, value in zip(asked, answer, strict=False)}
        if not self.q_sent:
            return None, pulses
        q = answer[len(asked)]
        if q not in b".+":
            raise RemoteProtocolError(f"Q answered {answer[len(asked):]!r}, expected b'.' or b'+'")
        return q == ord("+"), pulses


def poll_cycle_chars(request: PollRequest) -> int:
    """Character times from a poll's first byte on the wire to the last byte of its answer,
    with its pieces back to back: the board answers each line when its CR has arrived,
    behind its answer to the line before (answers and requests share no direction)."""
    probe = request.fresh()
    out = back = 0
    while not probe.done:
        answer_before = probe.answer_length
        out += len(probe.next_piece())
        answers = probe.answer_length - answer_before
        # The Q rides with the last QP line: the QP bytes leave at that line's CR, the Q's
        # byte once the two more characters of "Q\r" have arrived.
        if probe.q_sent:
            qp_end = out - len(_Q)
            back = max(back, qp_end) + answers - 1
            back = max(back, out) + 1
        else:
            back = max(back, out) + answers
    return back
