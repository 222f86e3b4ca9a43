"""A simulated camera: publishes one object on the table as a vision client would.

The object's world pose goes into the camera frame through the inverse of the camera's
configured extrinsics, so the coordinator's camera-to-world mapping is exercised for real."""

from __future__ import annotations

import asyncio
import math
import time

import numpy as np

from armhand.coordinator.cell_config import CellConfig
from armhand.kinematics import invert_transform, matrix_to_xyzabc, xyzabc_to_matrix
from armhand.runtime import Node
from armhand.schemas.vision import VisionObject, VisionObjects

IMAGE_LATENCY_S = 0.03  # a camera's exposure-to-publication delay, simulated


class SimulatedCamera:
    def __init__(self, node: Node, cell: CellConfig, *, camera: str = "cam0", label: str = "cube",
                 at: tuple[float, float, float, float] = (350.0, 0.0, 30.0, 0.0), rate_hz: float = 10.0,
                 moving_mm: float = 0.0, period_s: float = 20.0) -> None:
        self.node = node
        self.camera = camera
        self.label = label
        self.at = at
        self.rate_hz = rate_hz
        self.moving_mm = moving_mm
        self.period_s = period_s
        self.world_to_camera = invert_transform(cell.camera(camera))
        self._publisher = node.publisher(node.keys.vision_objects(camera))
        self._t0 = time.time()

    def object_in_world(self, t: float) -> np.ndarray:
        x, y, z, yaw = self.at
        if self.moving_mm:
            phase = 2 * math.pi * (t - self._t0) / self.period_s
            x, y = x + self.moving_mm * math.cos(phase), y + self.moving_mm * math.sin(phase)
        return xyzabc_to_matrix(np.array([x, y, z, 0.0, 0.0, yaw]))

    def frame(self) -> VisionObjects:
        image_t = time.time() - IMAGE_LATENCY_S
        in_camera = self.world_to_camera @ self.object_in_world(image_t)
        obj = VisionObject(id="1", label=self.label, score=0.97, pose=matrix_to_xyzabc(in_camera).tolist())
        return VisionObjects(camera=self.camera, image_t=image_t, objects=[obj])

    async def run(self, stop: asyncio.Event) -> None:
        period = 1.0 / self.rate_hz
        while not stop.is_set():
            self._publisher.publish(self.frame())
            try:
                async with asyncio.timeout(period):
                    await stop.wait()
            except TimeoutError:
                pass
