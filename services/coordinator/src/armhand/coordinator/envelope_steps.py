"""A sequence against the cell's safety envelope, step by step, before step 1 moves.

Each step's arm path (the joints its move goes through, or the arm standing where it is
for a hand-only step) is checked with the hand in the postures it has before the step and
the ones the step leaves it in: a synchronised step closes the hand while the arm moves,
and the arm server, which checks the same move again, knows only the hand's posture when
the move starts. Postures the plan cannot know count as the open and the fully flexed hand
(refuse rather than move in doubt): before the first step without a fresh hand state,
joints with no known position, and after `home` (its posture is the hand server's
calibration data) or `move_pulses` (raw pulses)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from armhand.kinematics import xyzabc_to_matrix
from armhand.kinematics.envelope import Envelope, doubt_postures, postures_for

__all__ = ["HandPostures", "StepEnvelope"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class HandPostures:
    """Postures the hand may have (M, 4, 5), each with what it is (for messages)."""

    q: FloatArray
    labels: tuple[str, ...]

    def __add__(self, other: HandPostures) -> HandPostures:
        keep = [i for i in range(len(other.labels)) if not any(np.array_equal(other.q[i], q) for q in self.q)]
        return HandPostures(np.concatenate([self.q, other.q[keep]]), self.labels + tuple(other.labels[i] for i in keep))


class StepEnvelope:
    """Follows the hand's posture through a sequence and checks each step's path.

    `hand_q`: the hand's posture as its state reports it (4x5, NaN = no known position),
    None when there is no fresh state from a connected hand; `lo`, `hi`: the usable joint
    ranges (what a clamped move goes to)."""

    def __init__(self, envelope: Envelope, hand_q: FloatArray | None, lo: FloatArray | None = None,
                 hi: FloatArray | None = None) -> None:
        self.envelope = envelope
        self.lo, self.hi = lo, hi
        if hand_q is None:
            self.hand = self._doubt("no fresh state from a connected hand")
        else:
            self.hand = self._known(np.asarray(hand_q, dtype=np.float64), "as the hand is when the sequence starts")

    def _doubt(self, why: str) -> HandPostures:
        return HandPostures(doubt_postures(self.envelope.bodies), (f"open ({why})", f"fully flexed ({why})"))

    def _known(self, J: FloatArray, what: str) -> HandPostures:
        postures = postures_for(J, self.envelope.bodies)
        if len(postures) == 1:
            return HandPostures(postures, (what,))
        return HandPostures(postures, (f"{what}, joints with no known position open",
                                       f"{what}, joints with no known position flexed"))

    def after(self, hand: dict[str, Any] | None, label: str) -> HandPostures:
        """The postures the hand part `hand` of step `label` leaves the hand in (it stays as
        it is without one)."""
        if hand is None or hand.get("op") not in ("move", "home", "move_pulses"):
            return self.hand
        if hand["op"] != "move":
            return self._doubt(f"after {label}'s {hand['op']}, whose angles the plan does not know")
        q = np.array([[np.nan if v is None else v for v in row] for row in hand["q"]], dtype=np.float64)
        if hand.get("clamp") and self.lo is not None and self.hi is not None:
            q = np.where(np.isnan(q), q, np.clip(q, self.lo, self.hi))
        what = f"as {label} leaves it"
        if len(self.hand.labels) == 1:
            return HandPostures(np.where(np.isnan(q), self.hand.q[0], q)[None], (what,))
        after = HandPostures(np.zeros((0, 4, 5)), ())
        for before, was in zip(self.hand.q, self.hand.labels, strict=True):
            after = after + HandPostures(np.where(np.isnan(q), before, q)[None], (f"{what}, from {was}",))
        return after

    def step(self, label: str, op: str, q_path: FloatArray, hand: dict[str, Any] | None, base: Any) -> str | None:
        """Check step `label`: the arm through `q_path` ((K, 6): its move's joints, or one row
        where it stands) with the hand before and after the step's hand part; `op` names the
        arm's move. Returns why it is refused, or None (and the hand's postures move on)."""
        after = self.after(hand, label)
        both = self.hand + after
        W0 = None if base is None else xyzabc_to_matrix(np.asarray(base, dtype=np.float64))
        violation = self.envelope.check_path(q_path, both.q, W0)
        if violation is not None:
            posture = "" if violation.posture is None else f" with the hand {both.labels[violation.posture]}"
            return f"{violation.message(op)}{posture} (the cell's envelope: {self.envelope.source})"
        self.hand = after
        return None

    def clear_with_any_hand(self, q_path: FloatArray, base: Any) -> bool:
        """Whether the arm's path stays clear with the hand open and fully flexed: what the
        arm server checks a move against while a hand move runs (it does not know where
        that move goes), so such a move may be sent while the hand still moves."""
        W0 = None if base is None else xyzabc_to_matrix(np.asarray(base, dtype=np.float64))
        return self.envelope.check_path(q_path, doubt_postures(self.envelope.bodies), W0) is None
