"""The example camera-PC client (plain zenoh + msgpack) feeds the coordinator's tracker."""

from __future__ import annotations

import asyncio
import subprocess
import sys
from pathlib import Path

import numpy as np

from armhand.coordinator.cell_config import load_cell_config
from armhand.coordinator.vision import VisionTracker
from armhand.runtime import Node
from armhand.schemas import KeySpace
from tests.fixtures.zenoh_helpers import listen_config

EXAMPLE = Path(__file__).resolve().parents[2] / "clients" / "python" / "examples" / "vision_client.py"


async def test_example_vision_client_detections_reach_the_world_frame(zenoh_endpoint):
    tracker = VisionTracker(load_cell_config())

    node = await Node.open(listen_config(zenoh_endpoint), KeySpace("armhand-test"), "coord")
    node.subscribe("armhand-test/vision/*/objects", tracker.on_objects)
    # Popen only starts the child (no wait): the loop keeps serving the node meanwhile.
    process = subprocess.Popen(  # noqa: ASYNC220
        [sys.executable, str(EXAMPLE), "--connect", zenoh_endpoint, "--prefix", "armhand-test"],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
    )
    try:
        async with asyncio.timeout(20):
            while "cam0" not in tracker.latest:
                await asyncio.sleep(0.05)
    finally:
        process.terminate()
        process.wait(5)
        node.close()
    found = tracker.find("cube")
    # 770 mm below a camera 800 mm above the table, looking down: on the table at z = 30.
    np.testing.assert_allclose(found.world[:3, 3], [350.0, 0.0, 30.0], atol=1e-6)
    np.testing.assert_allclose(found.world[:3, :3], np.eye(3), atol=1e-9)
    assert tracker.rejected == 0
