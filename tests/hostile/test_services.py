"""Hostile requests against real services over a real Zenoh session on loopback.

The kinematics service (in-process, every query key) and the hand server with its SSC-32
simulator over a pty get generated hostile requests: random msgpack values, command-shaped
maps, mutations of valid requests, raw bytes. Every request gets exactly one reply, either
ok or a refusal whose code is in ERROR_CODES and never `internal`; the service still answers
a valid request afterwards; a refused hand command puts no move line on the serial link.

The services run on an event loop in a background thread for the whole module, and the
test thread queries them with a plain Zenoh session, so hypothesis drives ordinary
synchronous functions.

Modest example counts by default; ``ARMHAND_HOSTILE_EXAMPLES=10000 uv run pytest
tests/hostile`` sends at least 10,000 requests per key.
"""

from __future__ import annotations

import collections
import contextlib
import time

import pytest
import zenoh
from hypothesis import given
from hypothesis import strategies as st

from armhand.kinservice.service import KinematicsService
from armhand.runtime import Node
from armhand.schemas import KeySpace
from tests.fixtures.hand_cell import PREFIX as hand_cell_prefix
from tests.fixtures.hand_cell import hand_cell
from tests.fixtures.zenoh_helpers import connect_config, free_port, listen_config
from tests.hostile.hostile_payloads import KIN_KINDS, KIN_VALID, UNIONS, pack, payloads
from tests.hostile.hostile_settings import TIMEOUT_S, hostile
from tests.hostile.hostile_zenoh import LoopThread, ask, check_one_reply, served

pytestmark = pytest.mark.timeout(TIMEOUT_S)

PREFIX = "armhand-hostile"
KEYS = KeySpace(PREFIX)


# -- kinematics -------------------------------------------------------------------------


@pytest.fixture(scope="module")
def kin_service():
    endpoint = f"tcp/127.0.0.1:{free_port()}"

    @contextlib.asynccontextmanager
    async def setup():
        node = await Node.open(listen_config(endpoint), KEYS, "kin")
        KinematicsService().declare(node)
        try:
            yield node
        finally:
            node.close()

    service = LoopThread(setup)
    session = zenoh.open(connect_config(endpoint))
    try:
        for _ in range(100):  # wait until the client session sees the queryables
            if len(ask(session, KEYS.kin("arm/fk"), pack(KIN_VALID["arm/fk"]))) == 1:
                break
            time.sleep(0.05)
        else:
            raise TimeoutError("the service's queryable never became reachable")
        yield session
    finally:
        session.close()
        service.close()


@pytest.mark.parametrize("query", sorted(KIN_KINDS))
def test_kinematics_valid_requests_are_answered(kin_service, query):
    replies = ask(kin_service, KEYS.kin(query), pack(KIN_VALID[query]))
    assert check_one_reply(replies, b"valid") is None


@pytest.mark.parametrize("query", sorted(KIN_KINDS))
@hostile(100)
@given(data=st.data())
def test_kinematics_hostile_requests_get_one_known_reply(kin_service, query, data):
    payload = data.draw(payloads([KIN_VALID[query]]), label="payload")
    check_one_reply(ask(kin_service, KEYS.kin(query), payload), payload)


@pytest.mark.parametrize("query", sorted(KIN_KINDS))
def test_kinematics_still_answers_after_the_storm(kin_service, query):
    """Runs after the hostile properties (file order): the service is still healthy."""
    replies = ask(kin_service, KEYS.kin(query), pack(KIN_VALID[query]))
    assert check_one_reply(replies, b"valid") is None


# -- the hand server with its simulator -------------------------------------------------


class CountingLines(collections.deque):
    """The simulator's bounded line history, also counting servo-move lines ever received
    (an int the test thread can read while the loop thread appends)."""

    moves = 0

    def append(self, line) -> None:
        if line.raw.lstrip().startswith(b"#"):
            self.moves += 1
        super().append(line)


@pytest.fixture(scope="module")
def hand(tmp_path_factory):
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    tmp = tmp_path_factory.mktemp("hostile-hand")

    def count_moves(service) -> None:
        sim = service.value.sim
        service.loop.call_soon_threadsafe(setattr, sim, "received_lines",
                                          CountingLines(sim.received_lines, maxlen=sim.received_lines.maxlen))

    with served(lambda: hand_cell(tmp, endpoint), endpoint, HAND_KEYS.hand_cmd, pack({"op": "get_state"}),
                prepare=count_moves) as served_cell:
        yield served_cell


HAND_KIND, HAND_OPS, HAND_VALID = UNIONS["hand"]
HAND_KEYS = KeySpace(hand_cell_prefix)  # the prefix hand_cell's server uses


@hostile(300)
@given(payload=payloads(HAND_VALID))
def test_hand_hostile_commands_get_one_reply_and_refusals_move_nothing(hand, payload):
    cell, session = hand
    before = cell.sim.received_lines.moves
    refusal = check_one_reply(ask(session, HAND_KEYS.hand_cmd, payload), payload)
    if refusal is None:
        time.sleep(0.05)  # an accepted move's line lands before the next request is judged
        # Stop: ends the move and cancels any move queued with mode 'wait', so a later
        # example's refusal is never blamed for this one's move.
        check_one_reply(ask(session, HAND_KEYS.hand_cmd, pack({"op": "stop"})), b"stop")
        time.sleep(0.02)
    else:
        time.sleep(0.005)
        moves = cell.sim.received_lines.moves
        assert moves == before, f"refused ({refusal.code}) yet a move line was sent: {payload!r:.200}"


def test_hand_still_answers_after_the_storm(hand):
    cell, session = hand
    replies = ask(session, HAND_KEYS.hand_cmd, pack({"op": "get_state"}))
    assert check_one_reply(replies, b"get_state") is None
    before = cell.sim.received_lines.moves
    replies = ask(session, HAND_KEYS.hand_cmd, pack({"op": "move_pulses", "pw": {"7": 1500}, "ms": 0}))
    assert check_one_reply(replies, b"move") is None
    deadline = time.monotonic() + 2.0
    while cell.sim.received_lines.moves == before and time.monotonic() < deadline:
        time.sleep(0.01)
    assert cell.sim.received_lines.moves > before, "an accepted move reached the simulator"
