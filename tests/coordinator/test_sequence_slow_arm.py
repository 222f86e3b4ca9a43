"""An arm slower than its model, on a whole cell of its own (its CR1 simulator runs slow):
no step that depends on an arm move starts on the model's prediction. The other rules of
overlapped sequences: tests/coordinator/one_cell/test_sequence_overlap.py."""

from __future__ import annotations

import pytest

from armhand.arm.simulator.cr1_simulator import CR1Simulator
from armhand.tools.bench.coord import POSES
from tests.fixtures.whole_cell import SimulatedCellHarness, ready

pytestmark = [pytest.mark.cell, pytest.mark.timeout(180)]

SLOW_ARM_SEQUENCE = {"name": "slow arm", "steps": [
    {"name": "arm", "arm": {"op": "mvj", "target": POSES[0]}},
    {"name": "hand after arm", "shape": "power", "settle_ms": 100},
    {"name": "arm after hand", "arm": {"op": "mvj", "target": POSES[1]}},
    {"name": "arm after arm", "arm": {"op": "mvj", "target": POSES[0]}},
    {"name": "sync after arm", "arm": {"op": "mvj", "target": POSES[1]}, "shape": "open"},
]}  # fmt: skip


async def test_an_arm_slower_than_its_model_is_still_waited_for():
    """The CR1 simulator runs its moves at 0.8 of real time: every arm move takes 25 % longer
    than the arm server's model predicts. No step that depends on an arm move may start on
    the prediction: the order holds, the sequence still completes."""
    cell = SimulatedCellHarness(prefix="armhand-t-overlap-slow")
    cell.cr1 = CR1Simulator(link_path=str(cell.supervisor.workdir / "cr1"), speed_factor=0.8)
    async with cell:
        await ready(cell)
        arm_before, hand_before = len(cell.arm_motions()), len(cell.hand_moves())
        accepted = await cell.client.coord.run(sequence=SLOW_ARM_SEQUENCE)
        final = await cell.client.coord.follow(accepted["sequence"], timeout=60)
        assert final["state"] == "done", final.get("reason")
        arm, hand = cell.arm_motions()[arm_before:], cell.hand_moves()[hand_before:]
        assert len(arm) == 4 and len(hand) == 2, (arm, hand)
        tolerance = 0.002
        assert hand[0][0] >= arm[0][1] - tolerance  # the hand waited for the arm's real end
        assert arm[1][0] >= hand[0][1] + 0.1 - tolerance
        assert arm[2][0] >= arm[1][1] - tolerance
        assert arm[3][0] >= arm[2][1] - tolerance and hand[1][0] >= arm[2][1] - tolerance
        assert abs(arm[3][0] - hand[1][0]) < 0.05
