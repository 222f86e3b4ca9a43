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
# In the refusal of a start_at that has passed (a commander that chose it may send again).
LATE_START = "in the past"

# How far ahead of now a synchronised start must be set for each line to make it: a
# commander (the coordinator) sets `start_at` = now + the largest lead of the devices it
# starts together. Each is the worst case from a request's arrival to its move's last byte
# on the controller's line, with the line at its configured rate:
# - CR1 at 9600 8E2 (800 characters/s): the poll exchange that may be on the wire when the
#   request arrives (JPOSF: 10 + ~90 characters, 125 ms; the server never stops an exchange
#   halfway, and its polls yield to commands only between exchanges), then the move's
#   temporary variable (`1;1;EXECPAH1=(...)(7,0)` ~60 characters and its QoK: 80 ms), then
#   the statement itself (`1;1;EXECMVS PAH1`: 20 ms, which the server times to end at
#   start_at), plus 20 ms for the hop from the commander and the path check.
ARM_START_LEAD_S = 0.245
#   Right after a move ended at its target the arm server asks only DSTATE (30 ms) for
#   ARM_QUIET_AFTER_END_S (it reads the final joints after that), so a commander that
#   reacts to the end within that time needs 30 + 80 + 20 + 25 ms.
ARM_QUIET_AFTER_END_S = 0.25
ARM_START_LEAD_AFTER_END_S = 0.155
# - SSC-32 at 115200 8N1 (11520 characters/s): the 16-servo move line (~128 characters:
#   11.1 ms), 3 ms for the hand server to take the line, up to 5.4 ms more when the poll's
#   own request line (`QP15...QP28`, 64 characters) is already on the wire, plus the hop.
#   `armhand bench hand` measures the least lead that works (15 ms); this is the worst case
#   rounded up.
HAND_START_LEAD_S = 0.03


def synchronised_lead_s(*leads: float) -> float:
    """The lead a start shared by devices with these leads needs: the longest."""
    return max(leads)


def check_start_at(start_at: float | None) -> None:
    """Refuse a start time in the past or implausibly far ahead (before anything is sent)."""
    if start_at is None:
        return
    ahead = start_at - time.time()
    if ahead < -LATE_TOLERANCE_S:
        raise Refused("timeout", f"start_at is {-ahead:.3f} s {LATE_START}; a synchronised start must be ahead of now")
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
