"""The coordinator against the real services (processes) and the simulators (this process):
the folder's one cell (conftest.py), each test starting by making the arm ready (or setting
the cell up as it needs), so none depends on what an earlier one left. The simulated camera
runs in this process too, one per test that needs it, seeing a cube at its first place."""

from __future__ import annotations

import asyncio
from collections.abc import AsyncIterator

import msgspec
import numpy as np
import pytest
import pytest_asyncio

from armhand.client.connection import open_node
from armhand.coordinator.cell_config import load_cell_config
from armhand.coordinator.sequences import pick_and_place
from armhand.coordinator.vision_sim import SimulatedCamera
from armhand.kinematics import as_transform
from armhand.runtime import Refused
from armhand.schemas import decode
from armhand.schemas.vision import VisionObjects
from armhand.tools.bench.coord import POSES, measure_sync
from tests.fixtures.whole_cell import SimulatedCellHarness, ready_from_anywhere, slow_sequence
from tests.fixtures.whole_cell import wait_moving as _wait_moving

pytestmark = [pytest.mark.cell, pytest.mark.timeout(120), pytest.mark.asyncio(loop_scope="package")]
CELL = load_cell_config()


@pytest_asyncio.fixture(loop_scope="package")
async def camera(cell: SimulatedCellHarness) -> AsyncIterator[tuple[SimulatedCamera, list[np.ndarray]]]:
    """A simulated camera seeing the cube at its first place, and the cube's world poses as
    the client receives its detections (in order)."""
    node = await open_node(prefix=cell.supervisor.prefix, connect=[cell.supervisor.endpoint],
                           multicast_scouting=False, mode="client", name="vision-cam0")
    seen: list[np.ndarray] = []
    first = asyncio.Event()

    def on_objects(_key: str, payload: bytes) -> None:
        message = decode(payload, VisionObjects)
        seen.extend(CELL.camera(message.camera) @ as_transform(np.array(o.pose)) for o in message.objects)
        first.set()

    watching = cell.client.node.subscribe(cell.client.node.keys.vision_objects(), on_objects)
    simulated = SimulatedCamera(node, CELL)
    stop = asyncio.Event()
    publishing = asyncio.create_task(simulated.run(stop))
    try:
        async with asyncio.timeout(10):
            await first.wait()
        yield simulated, seen
    finally:
        stop.set()
        await publishing
        watching.undeclare()
        node.close()


async def test_synchronised_steps_start_and_end_together(cell: SimulatedCellHarness):
    await ready_from_anywhere(cell)  # full joint override; the palm clear of the table
    starts, ends = await measure_sync(cell, 4)
    # Without start_at the hand would lead by a whole JPOSF poll (~0.1 s) or more.
    assert np.all(np.abs(starts) < 0.05), starts
    assert np.all(np.abs(ends) < 0.1), ends


async def test_stop_aborts_and_both_devices_stop(cell: SimulatedCellHarness):
    await ready_from_anywhere(cell, jovrd=15)
    accepted = await cell.client.coord.run(sequence=slow_sequence("stoppable"))
    await _wait_moving(cell)
    await cell.client.coord.stop()
    final = await cell.client.coord.follow(accepted["sequence"], timeout=10)
    assert final["state"] == "aborted" and "stop" in final["reason"]
    # Both stand still within the CR1's deceleration (its ACCEL time) and the hand's stop.
    async with asyncio.timeout(0.5):
        while cell.cr1.snapshot().moving or cell.ssc32.moving:
            await asyncio.sleep(0.01)


async def test_device_refusal_mid_sequence_aborts_with_the_reason(cell: SimulatedCellHarness):
    await ready_from_anywhere(cell)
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


async def test_whole_sequence_is_refused_before_any_move(cell: SimulatedCellHarness):
    await ready_from_anywhere(cell)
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


def _placed_within(poses: list[np.ndarray], place: tuple[float, ...], mm: float) -> bool:
    return bool(np.linalg.norm(poses[-1][:3, 3] - np.array(place[:3])) <= mm)


async def test_the_pick_carries_the_cube_to_its_place_and_vision_confirms_it(cell, camera):
    simulated, seen = camera
    await ready_from_anywhere(cell)
    accepted = await cell.client.coord.run(name="pick")
    final = await cell.client.coord.follow(accepted["sequence"], timeout=60)
    assert final["state"] == "done", final.get("reason")
    (check,) = final["checks"]
    assert check["name"] == "check the place" and check["ok"] and check["limit_mm"] == 10.0
    assert check["error_mm"] <= 10.0
    # The camera saw it lying, then lifted above the table with the hand, then at its place.
    lifted = [i for i, pose in enumerate(seen) if pose[2, 3] > CELL.place[2] + 50.0]
    assert lifted and np.allclose(seen[0][:3, 3], [350.0, 0.0, 30.0], atol=1e-6), seen[0]
    assert _placed_within(seen, CELL.place, 10.0) and simulated.world.held_with is None


async def test_a_cube_put_down_off_its_place_fails_the_pick_naming_the_distance(cell, camera):
    simulated, seen = camera
    await ready_from_anywhere(cell)
    assert simulated.world.held_with is None
    # The arm puts the cube down 25 mm along x from where the check expects it.
    off = (CELL.place[0] + 25.0, *CELL.place[1:])
    sequence = msgspec.to_builtins(pick_and_place(CELL, "cube", place=off, name="put down off its place"))
    sequence["steps"][-1]["check"]["at"] = list(CELL.place)
    accepted = await cell.client.coord.run(sequence=sequence)
    final = await cell.client.coord.follow(accepted["sequence"], timeout=60)
    assert final["state"] == "aborted" and final["step"] == len(sequence["steps"])
    (check,) = final["checks"]
    assert not check["ok"] and abs(check["error_mm"] - 25.0) < 1.0
    assert final["reason"].startswith("check_failed: step 10 (check the place): cube seen at (")
    assert f"{check['error_mm']:.1f} mm from where it should be" in final["reason"]
    assert _placed_within(seen, off, 1.0)  # it is where the arm put it
