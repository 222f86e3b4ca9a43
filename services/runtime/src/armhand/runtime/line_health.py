"""What is wrong with a device's line right now, as the driver sees it.

Fed by `DeviceLink` from every exchange: an answer that did not come (timeout), one that
could not be read (garbled), the line going away, and the time each answered round trip
took next to its wire time at the configured baud (a device answering much slower than
the line allows: a wrong or failing line). The state of both device servers carries the
current `fault` (None when the line is healthy); a change of fault kind is reported once
to `on_change`, so a fault that repeats every poll does not flood the event key.

Slowness is judged over a window of round trips, never one: a single late answer is the
scheduler of a busy 2-core machine, a window of them is the line."""

from __future__ import annotations

from collections import deque
from collections.abc import Callable

from armhand.runtime.serial_link import LineFraming

__all__ = ["FAULT_KINDS", "LineHealth", "emit_line_fault"]

FAULT_KINDS = ("timeout", "garbled", "slow", "disconnected")
# A window of round trips is "slow" when together they took this many times their wire
# time plus this much per round trip (scheduling jitter, the device's thinking).
SLOW_RATIO = 3.0
SLOW_SLACK_S = 0.01
SLOW_WINDOW = 9
# ... and never when they averaged under this: on a fast line (the hand's 115200 baud, a few
# milliseconds of wire per exchange) a loaded 2-core machine alone makes every round trip
# take ~20 ms, which 3x the wire time would call slow; while kernels compiled next to it, a
# hand poll (81 characters, 7 ms of wire) averaged 51 ms over a window and aborted the demo.
# A line at a tenth of the CR1's baud (a DSTATE: 300 ms) or a hundredth of the SSC-32's (a
# poll: 700 ms) is still well above it.
SLOW_FLOOR_S = 0.15

FaultHandler = Callable[[str | None, str | None], None]  # (kind or None, message or None)


class LineHealth:
    def __init__(self, framing: LineFraming, on_change: FaultHandler | None = None) -> None:
        self.framing = framing
        self.on_change = on_change
        self.kind: str | None = None
        self.fault: str | None = None
        self._trips: deque[tuple[float, int]] = deque(maxlen=SLOW_WINDOW)
        # Running sums over the window: this runs after every answer of every poll.
        self._took = 0.0
        self._chars = 0

    def answered(self, elapsed_s: float, chars: int) -> None:
        """A write and its complete answer took `elapsed_s` for `chars` characters."""
        if len(self._trips) == SLOW_WINDOW:
            old_took, old_chars = self._trips[0]
            self._took -= old_took
            self._chars -= old_chars
        self._trips.append((elapsed_s, chars))
        self._took += elapsed_s
        self._chars += chars
        slow = self._slowness()
        if slow is not None:
            self._set("slow", slow)
        else:
            self._set(None, None)

    def _slowness(self) -> str | None:
        if len(self._trips) < SLOW_WINDOW:
            return None
        took, chars, trips = self._took, self._chars, len(self._trips)
        wire = self.framing.wire_time_s(chars)
        if took <= max(SLOW_RATIO * wire + SLOW_SLACK_S * trips, SLOW_FLOOR_S * trips):
            return None
        rate = chars / took
        nominal = 1.0 / self.framing.char_time_s
        return (
            f"the device answers slowly: the last {len(self._trips)} exchanges took {took * 1000:.0f} ms for "
            f"{wire * 1000:.0f} ms of wire time ({rate:.0f} characters/s where {self.framing} carries {nominal:.0f}); "
            "check the baud rate and the cable"
        )

    def failed(self, kind: str, message: str) -> None:
        """An exchange failed: `kind` is one of FAULT_KINDS."""
        self._trips.clear()  # the next window starts after the failure
        self._took, self._chars = 0.0, 0
        self._set(kind, message)

    def _set(self, kind: str | None, message: str | None) -> None:
        changed = kind != self.kind
        self.kind, self.fault = kind, message
        if changed and self.on_change is not None:
            self.on_change(kind, message)


def emit_line_fault(emit: Callable[..., None], device: str, kind: str | None, message: str | None) -> None:
    """The event a device server publishes when its line's fault changes."""
    if kind is None:
        emit("fault_cleared", f"the {device} line is healthy again")
    else:
        emit("fault", message or kind, level="error", data={"fault": kind})
