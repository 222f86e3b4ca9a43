"""LineHealth's slow-line rule with numbers: a window of round trips against the wire time."""

from __future__ import annotations

from armhand.runtime.line_health import SLOW_WINDOW, LineHealth
from armhand.runtime.serial_link import LineFraming


def _health(baud: int, framing: str) -> tuple[LineHealth, list]:
    changes: list = []
    return LineHealth(LineFraming.parse(baud, framing), lambda kind, message: changes.append(kind)), changes


def test_a_loaded_machine_on_a_fast_line_is_not_a_slow_line():
    # The hand at 115200: 41 characters (3.6 ms of wire) answered in 21 ms each, as a busy
    # 2-core machine schedules it, was once taken for a slow line and aborted a sequence.
    health, changes = _health(115200, "8N1")
    for _ in range(3 * SLOW_WINDOW):
        health.answered(0.021, 41)
    assert health.kind is None and changes == []
    # A hand poll (81 characters, 7 ms of wire) taking 51 ms a round trip while kernels
    # compiled on the same cores: still the machine, not the line.
    for _ in range(SLOW_WINDOW):
        health.answered(0.051, 81)
    assert health.kind is None and changes == []


def test_a_fast_line_answering_100_times_slower_is_slow():
    health, changes = _health(115200, "8N1")
    for _ in range(SLOW_WINDOW):
        health.answered(0.703, 81)  # a whole poll (81 characters) at a hundredth of the baud
    assert health.kind == "slow" and changes == ["slow"] and "answers slowly" in health.fault


def test_the_arm_line_ten_times_slower_is_slow_and_recovers():
    health, changes = _health(9600, "8E2")
    for _ in range(SLOW_WINDOW):
        health.answered(0.035, 24)  # DSTATE and its answer at the baud: 30 ms of wire
    assert health.kind is None
    for _ in range(SLOW_WINDOW):
        health.answered(0.176, 24)  # the answer's 13 characters ten times slower
    assert health.kind == "slow"
    for _ in range(SLOW_WINDOW):
        health.answered(0.035, 24)
    assert health.kind is None and changes == ["slow", None]
