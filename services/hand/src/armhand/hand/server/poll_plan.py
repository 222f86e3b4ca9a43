"""Which poll the hand server sends next: a full one (every servo), or a light one (one
servo, in turn) when the board cannot have changed anything.

The SSC-32 is open loop: its pulses change only by a command on this line (each one
written here) or by a reset of the board, which switches every pulse off (QP 0). So
once a full reading taken after the latest command shows the hand at rest (Q '.', no
untimed move still settling), the pulses stay as read until the next command. At rest a
poll is then `QP<one channel>` and `Q` (6 or 7 bytes): Q every poll watches for motion; the
QP, a different channel each time, checks that the board still holds what was read. A
reset reads 0 on whichever channel is asked, and any reading that differs from the last
one makes the next poll full again. What the state shows at rest is therefore the last
reading of each servo, each re-read within 16 polls, every one confirmed within one poll
not to have been lost to a reset.

Full polls: while anything moves, after any command, after a reading that differs from
the last, after a poll that failed or that a command cut short, after a light poll that
took far longer than its wire time (or a full one that did), and at the first poll on a new connection. The slow
ones matter for the line's health (runtime.line_health): it calls a line slow only when
its exchanges average well above what a loaded machine adds to any exchange (0.15 s), and
a light poll's 2-byte answer never gets there even from a board 100 times slower than its
line; a full poll's 17 bytes do, so a suspect line is polled in full until it is judged,
with the one long QP line of old (its answer starts only after its CR, so its round trip
is the board's answer after the whole request, which the health's measure expects).

Sans-I/O: the poller passes what it knows and what the poll read."""

from __future__ import annotations

import math
from collections.abc import Mapping

from armhand.hand.server.poll_request import PER_LINE, PollRequest, poll_cycle_chars

__all__ = ["PollPlan"]

# A light poll slower than this many times its wire time, plus the slack, makes the next
# poll full (see the module's docstring); the same measure as the line's health uses.
_SUSPECT_RATIO = 3.0
_SUSPECT_SLACK_S = 0.01


class PollPlan:
    def __init__(self, channels: tuple[int, ...], char_time_s: float, per_line: int = PER_LINE) -> None:
        self.channels = channels
        self.char_time_s = char_time_s
        self._full = PollRequest.for_channels(channels, per_line)
        self._light = tuple(PollRequest.for_channels((channel,), 1) for channel in channels)
        self._one_line = PollRequest.for_channels(channels, len(channels))
        self._turn = 0
        # Round trips above these (by the request's shape) make the line suspect.
        self._suspect_s = {_shape(request): _SUSPECT_RATIO * poll_cycle_chars(request) * char_time_s + _SUSPECT_SLACK_S
                           for request in (self._full, self._light[0], self._one_line)}
        self._suspect = False
        self._need_full = True
        self._full_asked_at = -math.inf  # loop time the latest complete full reading was asked
        self.full_polls = self.light_polls = 0  # sent so far (tests, benchmarks)

    @property
    def full_request(self) -> PollRequest:
        return self._full.fresh()

    @property
    def light_request(self) -> PollRequest:
        return self._light[0].fresh()

    def cycle_chars(self, *, full: bool) -> int:
        """Character times of one poll of that kind, request and answer (see poll_cycle_chars)."""
        return poll_cycle_chars(self._full if full else self._light[0])

    @property
    def suspect(self) -> bool:
        """The latest poll took far longer than its wire time (see the module's docstring)."""
        return self._suspect

    def restart(self) -> None:
        """A new connection: nothing read on it counts yet."""
        self._need_full = True
        self._full_asked_at = -math.inf

    def next(self, *, moving: bool, command_written_at: float) -> PollRequest:
        if self._suspect:
            self.full_polls += 1
            return self._one_line.fresh()
        if self._need_full or moving or command_written_at >= self._full_asked_at:
            self.full_polls += 1
            return self._full.fresh()
        request = self._light[self._turn]
        self._turn = (self._turn + 1) % len(self._light)
        self.light_polls += 1
        return request.fresh()

    def took(self, request: PollRequest, asked_at: float, pulses: Mapping[int, int], last: Mapping[int, int], *,
             superseded: bool, took_s: float = 0.0) -> None:
        """What the poll `request` asked at `asked_at` read (`pulses`) in `took_s`, against
        the `last` reading of those channels; `superseded`: a command went out after it was asked."""
        full = len(request.asked) == len(self.channels)
        if full and request.q_sent and not superseded:
            self._need_full = False
            self._full_asked_at = asked_at
        elif request.cut or any(last.get(channel) != pulse for channel, pulse in pulses.items()):
            # A full poll cut short, or a reading that differs from the last (a reset reads 0).
            self._need_full = True
        # A slow line shows only in full polls (see the module's docstring).
        self._suspect = took_s > self._suspect_s.get(_shape(request), math.inf)
        if self._suspect:
            self._need_full = True

    def failed(self) -> None:
        """A poll got no (or no readable) answer: the next one reads everything."""
        self._need_full = True


def _shape(request: PollRequest) -> tuple[int, int]:
    return request.pieces, request.total_bytes
