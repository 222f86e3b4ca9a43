"""Samples handed from the event loop (where Node.subscribe delivers them) to the logging
thread, which takes them in batches.

Putting a sample is an append and nothing else, so the event loop — and behind it Zenoh's
callback threads — never waits for Rerun or a slow viewer. States, events and vision
objects are never dropped (the queue grows instead, and `backlog` shows it); camera images
are large and only the newest matter, so each camera keeps the newest `image_slots` and
drops the oldest."""

from __future__ import annotations

import threading
import time
from collections import deque
from dataclasses import dataclass

from armhand.schemas import KeySpace

ARM_STATE = "arm_state"
HAND_STATE = "hand_state"
EVENT = "event"
COORD_STATE = "coord_state"
VISION_OBJECTS = "vision_objects"
IMAGE = "image"
OTHER = "other"


@dataclass(frozen=True, slots=True)
class Sample:
    kind: str
    key: str
    payload: bytes
    received: float  # time.time() when the event loop had it


class KeyRouter:
    """What a key carries, from the key space: exact keys for the devices and the
    coordinator, and `P/vision/<camera>/objects` or `.../image` under `P/vision/**`."""

    def __init__(self, keys: KeySpace) -> None:
        self.keys = keys
        self._exact = {
            keys.arm_state: ARM_STATE, keys.hand_state: HAND_STATE, keys.coord_state: COORD_STATE,
            keys.arm_event: EVENT, keys.hand_event: EVENT, keys.coord_event: EVENT,
        }  # fmt: skip
        self._vision = keys.prefix + "/vision/"

    def subscriptions(self) -> list[str]:
        k = self.keys
        return [k.arm_state, k.hand_state, k.arm_event, k.hand_event, k.coord_event, k.coord_state, k.vision_all]

    def kind(self, key: str) -> str:
        kind = self._exact.get(key)
        if kind is not None:
            return kind
        if key.startswith(self._vision):
            if key.endswith("/objects"):
                return VISION_OBJECTS
            if key.endswith("/image"):
                return IMAGE
        return OTHER

    def source(self, key: str) -> str:
        """The publisher a key belongs to: 'arm', 'hand', 'coord', or 'vision/<camera>'."""
        rest = key[len(self.keys.prefix) + 1 :]
        parts = rest.split("/")
        if parts[0] == "vision" and len(parts) >= 2:
            return f"vision/{parts[1]}"
        return parts[0]


class Inbox:
    def __init__(self, router: KeyRouter, image_slots: int = 2) -> None:
        self.router = router
        self.image_slots = image_slots
        self._samples: deque[Sample] = deque()
        self._images: dict[str, deque[Sample]] = {}
        self._dropped_images: dict[str, int] = {}
        self._lock = threading.Lock()  # only around the image rings: deque appends are atomic
        self.received = 0

    def put(self, key: str, payload: bytes) -> None:
        """Node.subscribe's handler: runs on the event loop for every sample."""
        self.received += 1
        sample = Sample(self.router.kind(key), key, payload, time.time())
        if sample.kind != IMAGE:
            self._samples.append(sample)
            return
        with self._lock:
            ring = self._images.get(key)
            if ring is None:
                ring = self._images[key] = deque()
            if len(ring) >= self.image_slots:
                ring.popleft()
                self._dropped_images[key] = self._dropped_images.get(key, 0) + 1
            ring.append(sample)

    def take(self) -> tuple[list[Sample], list[Sample], dict[str, int]]:
        """Everything waiting: (samples in arrival order, images, images dropped per key)."""
        # Only what is there now: samples appended meanwhile wait for the next batch.
        popleft = self._samples.popleft
        samples = [popleft() for _ in range(len(self._samples))]
        with self._lock:
            images = [s for ring in self._images.values() for s in ring]
            for ring in self._images.values():
                ring.clear()
            dropped, self._dropped_images = self._dropped_images, {}
        return samples, images, dropped

    @property
    def backlog(self) -> int:
        return len(self._samples)
