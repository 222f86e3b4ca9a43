"""Synchronised starts (`start_at` on motion commands): both device servers hold their
line and send the move so that its last byte reaches the controller at `start_at`.

The cell's PCs are assumed to agree on the time to a few ms (NTP on a lab LAN); one PC
running both servers agrees with itself exactly."""

from __future__ import annotations

import asyncio
import time

from armhand.runtime.errors import Refused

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


async def sleep_until_send(start_at: float | None, wire_time_s: float) -> None:
    """Sleep until a line taking `wire_time_s` on the wire must be written to end at start_at."""
    if start_at is not None:
        await asyncio.sleep(max(0.0, start_at - time.time() - wire_time_s))
