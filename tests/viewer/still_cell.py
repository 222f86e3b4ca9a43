"""What the viewer tests show: a still cell (the arm at one pose with the hand half closed, a
cube seen by cam0 on the table), published once through a SyntheticCell, and the entities a
viewer must then hold."""

from __future__ import annotations

import asyncio
import time

import numpy as np

from armhand.client.monitor import entity_paths as paths
from armhand.tools.synthetic_cell import SyntheticCell

ARM_Q = np.array([-20.0, 25.0, 95.0, 0.0, 60.0, 0.0])
CAMERA = "cam0"
CAMERA_FLAG = f"{CAMERA}=350,0,800,180,0,0"  # 800 mm above the table, looking down
CUBE_IN_CAMERA = [10.0, 20.0, 760.0, 0.0, 0.0, 30.0]  # on the table
MESSAGES = 3 * 2 + 1  # arm + hand states, three of each; one vision message

ROBOT = f"{paths.CELL}/rv2a_talos/visual_geometries"
ARM_LINKS = [f"{ROBOT}/link{i}" for i in range(1, 7)]
HAND_LINKS = [f"{ROBOT}/{finger}_link2" for finger in ("index", "middle", "ring", "little")]
TABLE = f"{paths.ENVELOPE_KEEP_OUT}/table"
CUBE = f"{paths.VISION_3D}/{CAMERA}"


async def publish_still_cell(cell: SyntheticCell, timeout: float = 10.0) -> None:
    """Once every publisher reaches the monitor (Zenoh does not keep messages for a
    subscriber it has not met yet)."""
    vision = cell._vision[CAMERA] = cell.node.publisher(cell.node.keys.vision_objects(CAMERA))
    await cell.wait_for_subscribers(timeout)
    async with asyncio.timeout(timeout):
        while not vision._publisher.matching_status.matching:
            await asyncio.sleep(0.01)
    hand = cell.hand_joints_at(0.5)
    for _ in range(3):
        cell.publish_arm(ARM_Q, moving=False)
        cell.publish_hand(hand, moving=False)
    cell.publish_vision(CAMERA, [("c1", "cube", CUBE_IN_CAMERA)], image_t=time.time())


def missing_entities(entity_paths: set[str]) -> list[str]:
    """Which of the cell's parts (arm links, hand links, table, cube, the two robots'
    transforms) no entity path stands for: a link counts when the path or a child exists."""
    wanted = [*ARM_LINKS, *HAND_LINKS, TABLE, CUBE, paths.TF_ARM, paths.TF_HAND]
    return [w for w in wanted if not any(p == w or p.startswith(w + "/") for p in entity_paths)]
