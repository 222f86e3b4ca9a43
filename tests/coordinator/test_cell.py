"""The coordinator against the real services (processes) and the simulators (this process)."""

from __future__ import annotations

import asyncio

import numpy as np
import pytest

from armhand.runtime import Refused
from armhand.tools.bench.coord import POSES, measure_sync
from tests.fixtures.whole_cell import SimulatedCellHarness, slow_sequence
from tests.fixtures.whole_cell import ready as _ready
from tests.fixtures.whole_cell import wait_moving as _wait_moving

pytestmark = [pytest.mark.cell, pytest.mark.timeout(120)]


async def test_synchronised_steps_start_and_end_together():
    async with SimulatedCellHarness(prefix="armhand-t-sync") as cell:
        starts, ends = await measure_sync(cell, 4)
        # Without start_at the hand would lead by a whole JPOSF poll (~0.1 s) or more.
        assert np.all(np.abs(starts) < 0.05), starts
        assert np.all(np.abs(ends) < 0.1), ends


async def test_stop_aborts_and_both_devices_stop():
    async with SimulatedCellHarness(prefix="armhand-t-stop") as cell:
        await _ready(cell, jovrd=15)
        accepted = await cell.client.coord.run(sequence=slow_sequence("stoppable"))
        await _wait_moving(cell)
        await cell.client.coord.stop()
        final = await cell.client.coord.follow(accepted["sequence"], timeout=10)
        assert final["state"] == "aborted" and "stop" in final["reason"]
        await asyncio.sleep(0.5)  # the CR1 decelerates over its ACCEL time
        assert not cell.cr1.snapshot().moving and not cell.ssc32.moving


async def test_device_refusal_mid_sequence_aborts_with_the_reason():
    async with SimulatedCellHarness(prefix="armhand-t-refusal") as cell:
        await _ready(cell)
        sequence = {"name": "refused", "steps": [
            {"arm": {"op": "mvj", "target": POSES[1]}, "shape": "power"},
            {"name": "release control", "arm": {"op": "cntl", "on": False}},
            {"name": "move without control", "arm": {"op": "mvj", "target": POSES[0]}, "shape": "open"},
        ]}  # fmt: skip
        accepted = await cell.client.coord.run(sequence=sequence)
        final = await cell.client.coord.follow(accepted["sequence"], timeout=20)
        assert final["state"] == "aborted" and final["step"] == 3
        assert "arm" in final["reason"] and "6020" in final["reason"]  # the controller's refusal, named
        assert not cell.ssc32.moving  # the hand's stop was acknowledged before the abort was reported


async def test_whole_sequence_is_refused_before_any_move():
    async with SimulatedCellHarness(prefix="armhand-t-validate") as cell:
        await _ready(cell)
        moves_before = len(cell.arm_motions()), len(cell.hand_moves())
        bad = {
            "name": "bad",
            "steps": [{"shape": "open"}, {"name": "nowhere", "arm": {"op": "mov", "target": [2000.0, 0, 0, 0, 0, 0]}}],
        }
        with pytest.raises(Refused) as error:
            await cell.client.coord.run(sequence=bad)
        assert error.value.code == "unreachable" and "step 2 (nowhere)" in error.value.message
        await asyncio.sleep(0.3)
        assert (len(cell.arm_motions()), len(cell.hand_moves())) == moves_before
