"""Synchronised starts (`start_at` on motion commands): both device servers hold their
line and send the move so that its last byte reaches the controller at `start_at`.

The cell's PCs are assumed to agree on the time to a few ms (NTP on a lab LAN); one PC
running both servers agrees with itself exactly. The line is held while the start is
awaited, but not against a STOP (see line_arbiter)."""

from __future__ import annotations

import time

from armhand.runtime.errors import Refused
from armhand.runtime.line_arbiter import LineArbiter

MAX_START_AHEAD_S = 10.0
LATE_TOLERANCE_S = 0.02


def check_start_at(start_at: float | None) -> None:
    """Refuse a start time in the past or implausibly far ahead (before anything is sent)."""
    if start_at is None:
        return
    ahead = start_at - time.time()
    if ahead < -LATE_TOLERANCE_S:
        raise Refused("timeout", f"start_at is {-ahead:.3f} s in the past; a synchronised start must be ahead of now")
    if ahead > MAX_START_AHEAD_S:
        raise Refused("bad_request", f"start_at is {ahead:.1f} s ahead; at most {MAX_START_AHEAD_S:g} s is accepted")


def send_delay_s(start_at: float | None, wire_time_s: float) -> float:
    """How long from now a line taking `wire_time_s` on the wire must wait to end at start_at."""
    return 0.0 if start_at is None else max(0.0, start_at - time.time() - wire_time_s)


async def hold_until_send(arbiter: LineArbiter, start_at: float | None, wire_time_s: float,
                          since: int | None) -> None:
    """With the line held, until a line taking `wire_time_s` must be written to end at
    start_at. A STOP that asks for the line meanwhile goes first: a move (`since`, see
    LineArbiter) is dropped (StoppedFirst, nothing of its line written); anything else
    gets the line back after the STOP and keeps waiting for its moment."""
    while not await arbiter.pause(send_delay_s(start_at, wire_time_s), since):
        pass
