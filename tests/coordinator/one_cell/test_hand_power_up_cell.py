"""The coordinator and a hand just powered up, on the folder's one cell (conftest.py; services
as processes, simulators in this process): a sequence whose first hand step is timed is
refused before step 1 moves; one that starts with `home` runs. The board is power cycled
under the live link first (an earlier test on the cell has homed it); the hand server sees
that at its next poll, as it sees a board that starts unpowered at its handshake."""

from __future__ import annotations

import asyncio

import pytest

from armhand.runtime import Refused
from armhand.tools.bench.coord import POSES
from tests.fixtures.whole_cell import SimulatedCellHarness, ready_from_anywhere

pytestmark = [pytest.mark.cell, pytest.mark.timeout(120), pytest.mark.asyncio(loop_scope="package")]


async def _power_cycled(cell: SimulatedCellHarness) -> None:
    """The board powered off and on, once the hand server has seen it."""
    await cell.client.hand.wait_stop()
    cell.power_cycle_hand()
    async with asyncio.timeout(5):
        while len((await cell.client.hand.get_state()).unpositioned) != 16:
            await asyncio.sleep(0.01)


async def test_a_sequence_is_refused_up_front_unless_it_homes_the_hand_first(cell: SimulatedCellHarness):
    hand, coord = cell.client.hand, cell.client.coord
    await ready_from_anywhere(cell)
    await _power_cycled(cell)
    moves_before = len(cell.arm_motions()), len(cell.hand_moves())
    timed_first = {"name": "grab", "steps": [
        {"name": "reach", "arm": {"op": "mvj", "target": POSES[0]}},
        {"name": "grab", "arm": {"op": "mvj", "target": POSES[1]}, "shape": "power"},
    ]}  # fmt: skip
    with pytest.raises(Refused) as error:
        await coord.run(sequence=timed_first)
    message = error.value.message
    assert error.value.code == "not_ready" and message.startswith("step 2 (grab): ")
    assert "finger 1 (index) q2 (channel 15)" in message and "send `home` first" in message
    await asyncio.sleep(0.3)
    assert (len(cell.arm_motions()), len(cell.hand_moves())) == moves_before  # step 1 never moved

    homed = {"name": "homed grab", "steps": [{"name": "home", "hand": {"op": "home"}}, *timed_first["steps"]]}
    accepted = await coord.run(sequence=homed)
    final = await coord.follow(accepted["sequence"], timeout=60)
    assert final["state"] == "done", final.get("reason")
    state = await hand.get_state()
    assert state.unpositioned == [] and not state.moving
    assert cell.ssc32.model.last_move_duration_s > 0.1  # the grasp took the arm's time, not a jump
