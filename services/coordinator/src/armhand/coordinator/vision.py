"""Targets from vision: the latest detections per camera, mapped into the world through
the camera's extrinsics, refused when stale."""

from __future__ import annotations

import asyncio
import time
from dataclasses import dataclass

import numpy as np

from armhand.coordinator.cell_config import CellConfig
from armhand.kinematics import as_transform
from armhand.runtime import Refused
from armhand.schemas import decode
from armhand.schemas.vision import VisionObjects


@dataclass(frozen=True)
class Detection:
    camera: str
    id: str
    label: str
    score: float
    image_t: float
    world: np.ndarray  # 4x4 object pose in the world


class VisionTracker:
    def __init__(self, cell: CellConfig) -> None:
        self.cell = cell
        self.latest: dict[str, VisionObjects] = {}
        self.rejected = 0
        self._arrived = asyncio.Event()

    def on_objects(self, key: str, payload: bytes) -> None:
        """Subscriber callback for P/vision/<camera>/objects (runs on the event loop)."""
        try:
            message = decode(payload, VisionObjects)
        except ValueError:
            self.rejected += 1  # a bad publication is ignored, never fatal
            return
        self.latest[message.camera] = message
        self._arrived.set()
        self._arrived.clear()  # wakes current waiters only: each waits for the next message

    async def wait_fresh(self, label: str, camera: str | None = None, timeout: float = 2.0) -> None:
        """Give a camera that is briefly late (a loaded PC, a dropped frame) up to `timeout`
        to deliver a fresh detection before the sequence is refused as stale."""
        loop = asyncio.get_running_loop()
        deadline = loop.time() + timeout
        while True:
            try:
                self.find(label, camera)
                return
            except Refused:
                if loop.time() >= deadline:
                    return  # planning will refuse with the reason
            try:
                async with asyncio.timeout(max(0.0, deadline - loop.time())):
                    await self._arrived.wait()
            except TimeoutError:
                return

    async def seen_after(self, label: str, camera: str | None, since: float, timeout: float) -> Detection:
        """The first detection of `label` from an image taken after `since` (UNIX s), waiting up
        to `timeout` for one; Refused (`not_ready`, saying why) when none came."""
        loop = asyncio.get_running_loop()
        deadline = loop.time() + timeout
        while True:
            why: Refused | None = None
            try:
                found = self.find(label, camera)
                if found.image_t > since:
                    return found
            except Refused as error:
                why = error
            if loop.time() >= deadline:
                where = f"camera {camera!r}" if camera else "any camera"
                detail = f": {why.message}" if why is not None else ""
                raise Refused("not_ready", f"no {label!r} seen by {where} in an image taken within {timeout:g} s "
                                           f"after the moves ended{detail}")
            try:
                async with asyncio.timeout(max(0.0, deadline - loop.time())):
                    await self._arrived.wait()
            except TimeoutError:
                pass

    def find(self, label: str, camera: str | None = None, now: float | None = None) -> Detection:
        """The freshest, best-scoring object with `label` (on `camera`, or any camera)."""
        now = time.time() if now is None else now
        cameras = [camera] if camera else sorted(self.latest)
        best: Detection | None = None
        newest_age: float | None = None
        for name in cameras:
            message = self.latest.get(name)
            if message is None:
                continue
            age = now - message.image_t
            newest_age = age if newest_age is None else min(newest_age, age)
            if age > self.cell.max_age_s:
                continue
            extrinsics = self.cell.camera(name)
            for obj in message.objects:
                if obj.label != label:
                    continue
                candidate = Detection(name, obj.id, obj.label, obj.score, message.image_t,
                                      extrinsics @ as_transform(np.asarray(obj.pose, dtype=float)))
                if best is None or candidate.score > best.score:
                    best = candidate
        if best is not None:
            return best
        where = f"camera {camera!r}" if camera else "any camera"
        if newest_age is not None and newest_age > self.cell.max_age_s:
            raise Refused("not_ready", f"the latest detections from {where} are {newest_age:.2f} s old; "
                          f"at most {self.cell.max_age_s} s is accepted (is the vision client running?)")
        raise Refused("not_ready", f"no fresh {label!r} seen by {where}")
