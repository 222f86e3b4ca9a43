"""When a sequence step's moves end, and when the next step may start: the coordinator's
bookkeeping of the moves it has not yet seen end (see runner for the rule it serves)."""

from __future__ import annotations

import asyncio
import time
from typing import Any

from armhand.coordinator.planning import PlannedStep
from armhand.runtime.sync_start import ARM_START_LEAD_S, HAND_START_LEAD_S, synchronised_lead_s

__all__ = ["ARM_END_MARGIN_S", "ARM_MODEL_ERROR", "HAND_END_MARGIN_S", "LATE_MARGIN_S", "Moving", "after_end_s",
           "lead_s", "predicted_s"]

# A step handed over before the earlier moves ended starts this long after their predicted
# end. The arm server sees the end with a DSTATE timed 10 ms after it (answered 16 ms
# later at 9600 baud), then writes the statement (20 ms): 46 ms, plus 24 ms for the
# server's own work; and the model may be off for a real arm (the timing calibration fits
# within 1.4 %): 5 % of what is left of the move. The SSC-32 ends a move on its own clock:
# the hand server needs only its reaction.
ARM_END_MARGIN_S = 0.07
ARM_MODEL_ERROR = 0.05
HAND_END_MARGIN_S = 0.03
# On a loaded machine ends are seen later: a device's margin then follows the latest end
# seen so far in the sequence (the coordinator's view, later than the server's) plus this.
LATE_MARGIN_S = 0.02


class Moving:
    """A device's move not yet seen ended: the step it belongs to, the device's answer to
    `wait_stop`, and when it should end (time.time(); None: not predicted)."""

    def __init__(self, device: str, step: int, ended: asyncio.Future, predicted_end: float | None,
                 settle_s: float) -> None:
        self.device = device
        self.step = step
        self.ended = ended
        self.predicted_end = predicted_end
        self.settle_s = settle_s
        self.seen_at: float | None = None  # time.time() when the device answered it ended
        ended.add_done_callback(self._answered)

    def _answered(self, future: asyncio.Future) -> None:
        if not future.cancelled() and future.exception() is None:
            self.seen_at = time.time()


def lead_s(with_arm: bool, with_hand: bool) -> float:
    leads = ([ARM_START_LEAD_S] if with_arm else []) + ([HAND_START_LEAD_S] if with_hand else [])
    return synchronised_lead_s(*leads) if leads else 0.0


def after_end_s(device: str, moving: Moving, late_s: float) -> float:
    """How long after a move's predicted end the next step may start: its settle time, and
    at least the time its server needs to see the end and react (meanwhile the settle
    runs), or longer if its ends were seen later than that in this sequence (`late_s`: a
    loaded machine), plus, for the arm, what the model may be off by."""
    if device == "hand":
        return max(moving.settle_s, HAND_END_MARGIN_S, late_s + LATE_MARGIN_S)
    left = 0.0 if moving.predicted_end is None else max(0.0, moving.predicted_end - time.time())
    return max(moving.settle_s, ARM_END_MARGIN_S, late_s + LATE_MARGIN_S) + ARM_MODEL_ERROR * left


def predicted_s(step: PlannedStep, arm_reply: dict[str, Any] | None, hand_reply: dict[str, Any] | None) -> float:
    """The step's time as the devices predicted it on acceptance (the plan's where they did not say)."""
    arm_s = step.arm_seconds
    if arm_reply is not None and arm_reply.get("predicted_s") is not None:
        arm_s = float(arm_reply["predicted_s"])
    hand_s = (step.hand_ms or 0) / 1000.0 if step.hand else 0.0
    if hand_reply is not None and hand_reply.get("ms") is not None:
        hand_s = float(hand_reply["ms"]) / 1000.0
    return max(arm_s, hand_s) + step.settle_ms / 1000.0
