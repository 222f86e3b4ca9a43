"""The cell's safety envelope as the arm server applies it: every move's path, with the hand
in every posture it may have while the arm moves, against the keep-out volumes and the
workspace (armhand.kinematics.envelope), before any byte of the move goes out.

What the arm server knows of the hand comes from the hand server's publications alone
(P/hand/state, P/hand/event, P/alive/hand, decoded with armhand.schemas): the posture it
reads back, whether a move runs, and the angles a move was sent to when its `accepted`
event carries them (`data["q"]`, 4x5, NaN or nil = left). Where that leaves the posture in
doubt, the open and the fully flexed hands are checked as well: no hand state seen yet, the
last one older than HAND_STATE_STALE_S, the hand disconnected or its server gone, a joint
with no known position (NaN), or a move running to angles not announced."""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from armhand.kinematics import xyzabc_to_matrix
from armhand.kinematics.envelope import BodyModel, Envelope, HandSegments, doubt_postures, postures_for
from armhand.runtime import Node, Refused
from armhand.runtime.latest_sample import LatestSample
from armhand.schemas import BadRequest, decode
from armhand.schemas.events import Event
from armhand.schemas.hand import HandState

__all__ = ["HAND_STATE_STALE_S", "EnvelopeCheck", "EnvelopeGuard", "HandView", "use_envelope"]

FloatArray = NDArray[np.float64]

# A hand state older than this no longer says where the fingers are (the hand server
# publishes one every poll cycle, 5 to 100 times a second).
HAND_STATE_STALE_S = 2.0
_HAND_MOTION_OPS = ("move", "move_pulses", "home")
_MOVE_ENDS = ("done", "stopped", "error", "disconnected")


class HandView:
    """The hand's posture as the arm server last heard it: its newest state (`follow`, read
    when a move is checked; `on_state` for a state handed over directly), events and
    liveliness on the event loop (`on_event`, `on_alive`); `postures()` answers a move's check."""

    def __init__(self) -> None:
        self._state_payload: bytes | None = None
        self._state: HandState | None = None
        self._state_seen = 0.0  # time.monotonic() of the last state
        self._alive = True
        # A hand move announced `accepted` and not yet seen over: when (the hand's clock) and
        # the angles it was sent to, if the event said.
        self._move_since: float | None = None
        self._move_q: FloatArray | None = None
        # States kept on Zenoh's thread and read when a move is checked: following the hand's
        # ~90 states/s on the loop cost the arm server about 5 % of a core at rest.
        self._latest: LatestSample | None = None
        self._latest_count = 0

    def follow(self, latest: LatestSample) -> None:
        self._latest = latest

    def on_state(self, _key: str, payload: bytes) -> None:
        # Kept undecoded: states arrive up to 100 times a second, a move reads one.
        self._state_payload, self._state = payload, None
        self._state_seen = time.monotonic()

    def on_event(self, _key: str, payload: bytes) -> None:
        try:
            event = decode(payload, Event)
        except BadRequest:
            return
        if event.kind == "accepted" and event.op in _HAND_MOTION_OPS and event.data.get("channels"):
            self._move_since, self._move_q = event.t, _angles(event.data.get("q"))
        elif event.kind in _MOVE_ENDS:
            self._move_since, self._move_q = None, None

    def on_alive(self, _key: str, alive: bool) -> None:
        self._alive = alive

    def state(self) -> HandState | None:
        sample = self._latest.latest if self._latest is not None else None
        if sample is not None and sample.count != self._latest_count:
            self._latest_count = sample.count
            self.on_state("", sample.payload)
            self._state_seen = sample.received_at
        if self._state is None and self._state_payload is not None:
            try:
                self._state = decode(self._state_payload, HandState)
            except BadRequest:
                self._state_payload = None
        return self._state

    def postures(self, bodies: BodyModel) -> tuple[FloatArray, tuple[str, ...]]:
        """(M, 4, 5) postures to check and what each one is, for messages."""
        doubt = doubt_postures(bodies)
        state = self.state()
        if state is None:
            return doubt, ("open (no hand state seen yet)", "fully flexed (no hand state seen yet)")
        now_q = np.array(state.q, dtype=np.float64)
        postures, labels = _with_unknown(now_q, bodies, "as the hand reports it")
        if self._move_since is not None and not state.moving and state.t > self._move_since:
            self._move_since, self._move_q = None, None  # a later state shows the move over
        why = self._doubt(state)
        if state.moving or self._move_since is not None:
            if self._move_q is not None:
                target = np.where(np.isnan(self._move_q), now_q, self._move_q)
                more, more_labels = _with_unknown(target, bodies, "where its running move goes")
                postures, labels = np.concatenate([postures, more]), labels + more_labels
            elif why is None:
                why = "a hand move runs to angles the arm was not told"
        if why is not None:
            postures = np.concatenate([postures, doubt])
            labels = labels + (f"open ({why})", f"fully flexed ({why})")
        return postures, labels

    def _doubt(self, state: HandState) -> str | None:
        if not self._alive:
            return "the hand server is gone"
        if time.monotonic() - self._state_seen > HAND_STATE_STALE_S:
            return f"no hand state for over {HAND_STATE_STALE_S:g} s"
        if not state.connected:
            return "the SSC-32 is not connected"
        return None


def _with_unknown(J: FloatArray, bodies: BodyModel, what: str) -> tuple[FloatArray, tuple[str, ...]]:
    """A posture with NaN joints (no known position) as the postures that stand for it."""
    postures = postures_for(J, bodies)
    if len(postures) == 1:
        return postures, (what,)
    return postures, (f"{what}, joints with no known position open", f"{what}, joints with no known position flexed")


def _angles(value) -> FloatArray | None:
    try:
        q = np.array([[np.nan if v is None else v for v in row] for row in value], dtype=np.float64)
    except (TypeError, ValueError):
        return None
    return q if q.shape == (4, 5) else None


@dataclass(frozen=True)
class EnvelopeCheck:
    """One move's envelope: the volumes, the hand's postures as they were when the move was
    prepared, and the arm's BASE. Immutable, so a worker thread may use it."""

    envelope: Envelope
    hand: HandSegments
    labels: tuple[str, ...]
    base: FloatArray  # 4x4

    def path(self, q_points: FloatArray, op: str) -> None:
        """Refuse `op` (out_of_range) if its joint path through `q_points` ((K, 6): a joint
        move's two ends, or the joints an MVS or arc is followed through) brings a body into
        a keep-out volume or out of the workspace anywhere."""
        violation = self.envelope.check_path(q_points, self.hand, self.base)
        if violation is None:
            return
        hand = "" if violation.posture is None else f" with the hand {self.labels[violation.posture]}"
        raise Refused("out_of_range", f"{violation.message(op)}{hand}; nothing was sent "
                                      f"(the cell's envelope: {self.envelope.source})")

    def same_hand(self, other: EnvelopeCheck | None) -> bool:
        return other is not None and np.array_equal(self.hand.postures, other.hand.postures)


class EnvelopeGuard:
    """The envelope and the hand's posture for the arm server's moves."""

    def __init__(self, envelope: Envelope | None = None) -> None:
        self.envelope = envelope if envelope is not None else Envelope.from_file()
        self.hand = HandView()
        self._segments: tuple[bytes, HandSegments] | None = None
        # Its kernels load with the server's others (ArmServer.prepare), not here on the loop.

    def watch(self, node: Node) -> None:
        """Follow the hand server's state, events and liveliness on `node`."""
        keys = node.keys
        self.hand.follow(node.keep_latest(keys.hand_state))
        node.subscribe(keys.hand_event, self.hand.on_event)
        node.watch_alive(keys.alive("hand"), self.hand.on_alive)

    def snapshot(self, base_xyzabc: FloatArray) -> EnvelopeCheck:
        postures, labels = self.hand.postures(self.envelope.bodies)
        key = postures.tobytes()
        if self._segments is None or self._segments[0] != key:  # building them costs more than a check
            self._segments = (key, self.envelope.hand(postures))
        return EnvelopeCheck(self.envelope, self._segments[1], labels, xyzabc_to_matrix(np.asarray(base_xyzabc)))


def use_envelope(server: Any, envelope: Envelope | None = None) -> EnvelopeGuard:
    """Give an ArmServer's moves `envelope` (default: the packaged one) and the hand's
    posture from the hand server's publications on the server's node."""
    guard = EnvelopeGuard(envelope) if envelope is not None else server.ops.envelope
    guard.watch(server.node)
    server.ops.envelope = guard
    return guard
