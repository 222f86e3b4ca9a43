"""A reply never overtakes what its op caused: when the caller has the reply, a subscriber
already has the op's event (accepted, refused, error) and the state it changed."""

from __future__ import annotations

import pytest

from armhand.client import Refused
from armhand.schemas import decode_plain
from tests.fixtures.arm_cell import READY_Q, arm_cell

pytestmark = pytest.mark.timeout(60)


def _ops_of(cell, kind: str) -> list[str | None]:
    return [event["op"] for event in cell.events_of(kind)]


async def test_events_and_state_arrive_before_the_reply(tmp_path, zenoh_endpoint):
    async with arm_cell(tmp_path, zenoh_endpoint) as cell:
        states: list[dict] = []
        cell.client.node.subscribe(cell.client.node.keys.arm_state,
                                   lambda _k, payload: states.append(decode_plain(payload)))
        arm = cell.arm

        with pytest.raises(Refused) as refusal:  # the controller refuses: no operation right yet
            await arm.servo(True)
        assert refusal.value.code == "not_ready"
        assert [e["data"]["no"] for e in cell.events_of("error") if e["op"] == "servo"] == [6020]

        await arm.cntl(True)
        assert "cntl" in _ops_of(cell, "accepted")
        await arm.servo(True)
        await arm.ovrd(37)
        assert "ovrd" in _ops_of(cell, "accepted")
        assert any(state["ovrd"] == 37 for state in states)  # the state the op changed, already out

        with pytest.raises(Refused) as refusal:  # the server refuses: J3 beyond its limit
            await arm.mvj([0, 30, 200, 0, 45, 0])
        assert refusal.value.code == "out_of_range"
        assert "mvj" in _ops_of(cell, "refused")

        reply = await arm.mvj(READY_Q)
        moves = [e for e in cell.events_of("accepted") if e["op"] == "mvj"]
        assert len(moves) == 1  # the move's own acceptance (with its plan), not a second one
        assert moves[0]["data"]["predicted_s"] == reply["predicted_s"]
        assert moves[0]["data"]["final_q"] == pytest.approx(READY_Q)
        await arm.wait_stop(timeout_s=10)
