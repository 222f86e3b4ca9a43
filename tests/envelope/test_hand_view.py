"""What the arm server takes the hand's posture to be, from the hand server's publications
(encoded as the hand server encodes them): one posture when it is known, the open and the
fully flexed hands as well whenever it is in doubt."""

from __future__ import annotations

import math

import numpy as np

from armhand.arm.server.envelope_guard import EnvelopeGuard, HandView
from armhand.kinematics.envelope import Envelope, doubt_postures
from armhand.schemas import encode
from armhand.schemas.events import Event
from armhand.schemas.hand import HandState

BODIES = Envelope.from_file().bodies
DOUBT = doubt_postures(BODIES)
OPEN = np.zeros((4, 5))
POWER = np.array([[0, 0, 0, 0, 70], [60, 60, 60, 60, 10], [60, 60, 60, 60, 40], [40, 40, 40, 40, 30]], dtype=float)


def state(q: np.ndarray, *, t: float, moving: bool = False, connected: bool = True) -> bytes:
    return encode(HandState(connected=connected, moving=moving, q=np.asarray(q, dtype=float).tolist(), t=t))


def event(kind: str, *, t: float, op: str = "move", **data) -> bytes:
    return encode(Event(kind=kind, op=op, data=data, t=t))


def postures(view: HandView) -> tuple[np.ndarray, tuple[str, ...]]:
    return view.postures(BODIES)


def has(postures_: np.ndarray, J: np.ndarray) -> bool:
    return any(np.allclose(p, J) for p in postures_)


def test_no_hand_state_means_the_open_and_the_flexed_hand():
    got, labels = postures(HandView())
    assert np.array_equal(got, DOUBT) and all("no hand state seen yet" in label for label in labels)


def test_a_known_posture_standing_still_is_the_one_checked():
    view = HandView()
    view.on_state("k", state(POWER, t=10.0))
    got, labels = postures(view)
    assert len(got) == 1 and np.allclose(got[0], POWER) and labels == ("as the hand reports it",)


def test_joints_with_no_known_position_are_checked_open_and_flexed():
    view = HandView()
    q = POWER.copy()
    q[1, 4] = math.nan  # the thumb's q2 has no known position
    view.on_state("k", state(q, t=10.0))
    got, labels = postures(view)
    assert len(got) == 2 and got[0][1, 4] == 0.0 and got[1][1, 4] == DOUBT[1][1, 4]
    assert np.allclose(np.delete(got[0].ravel(), 9), np.delete(POWER.ravel(), 9))
    assert "no known position" in labels[0]


def test_a_running_move_adds_where_it_goes_or_doubt_when_not_told():
    view = HandView()
    view.on_state("k", state(OPEN, t=10.0))
    # Told where the move goes (NaN/nil = left where it is): that posture too.
    target = POWER.tolist()
    target[0][0] = None
    view.on_event("k", event("accepted", t=10.1, ms=500, channels=[7, 8], q=target))
    got, labels = postures(view)
    assert len(got) == 2 and has(got, OPEN) and has(got, POWER) and "running move" in labels[1]
    view.on_event("k", event("done", t=10.6))
    assert len(postures(view)[0]) == 1
    # Not told: the open and the flexed hands as well, until a later state shows it over.
    view.on_event("k", event("accepted", t=11.0, ms=500, channels=[7, 8]))
    got, labels = postures(view)
    assert len(got) == 3 and has(got, DOUBT[1]) and "not told" in labels[-1]
    view.on_state("k", state(OPEN, t=10.9))  # published before the move was sent: says nothing of it
    assert len(postures(view)[0]) == 3
    view.on_state("k", state(POWER, t=11.6))
    got, _ = postures(view)
    assert len(got) == 1 and np.allclose(got[0], POWER)


def test_a_disconnected_hand_or_a_lost_hand_server_is_doubt():
    view = HandView()
    view.on_state("k", state(POWER, t=10.0, connected=False))
    got, labels = postures(view)
    assert len(got) == 3 and "not connected" in labels[-1]
    view.on_state("k", state(POWER, t=10.1))
    view.on_alive("k", False)
    got, labels = postures(view)
    assert len(got) == 3 and "gone" in labels[-1]


def test_the_guard_reuses_the_hand_segments_while_the_posture_stays():
    guard = EnvelopeGuard()
    guard.hand.on_state("k", state(POWER, t=10.0))
    first = guard.snapshot(np.zeros(6))
    assert guard.snapshot(np.zeros(6)).hand is first.hand and first.same_hand(guard.snapshot(np.zeros(6)))
    guard.hand.on_state("k", state(OPEN, t=10.1))
    assert not first.same_hand(guard.snapshot(np.zeros(6)))
