"""Counting by seq, and the hand-over from the event loop to the logging thread."""

from __future__ import annotations

from armhand.client.monitor.inbox import ARM_STATE, EVENT, IMAGE, OTHER, VISION_OBJECTS, Inbox, KeyRouter
from armhand.client.monitor.streams import StreamStats
from armhand.schemas import KeySpace

KEYS = KeySpace("lab/cell1")


def test_gaps_restarts_and_reordering_are_told_apart():
    stats = StreamStats()
    key = stats.of("lab/cell1/arm/state")
    assert [key.observe_seq("runA", s) for s in (1, 2, 3, 6, 7)] == [0, 0, 0, 2, 0]
    assert key.observe_seq("runA", 5) == 0  # late: reordered, not a gap
    assert key.observe_seq("runB", 1) == 0  # the publisher restarted: no gap
    assert key.observe_seq("runB", 3) == 1
    assert (key.gaps, key.missing, key.out_of_order, len(key.runs)) == (2, 3, 1, 2)
    assert key.first_seq == 1
    key.messages = 8
    assert "lab/cell1/arm/state" in stats.table() and stats.total_missing == 3


def test_keys_are_routed_by_the_key_space():
    router = KeyRouter(KEYS)
    assert router.kind("lab/cell1/arm/state") == ARM_STATE
    assert router.kind("lab/cell1/coord/event") == EVENT
    assert router.kind("lab/cell1/vision/cam0/objects") == VISION_OBJECTS
    assert router.kind("lab/cell1/vision/cam0/image") == IMAGE
    assert router.kind("lab/cell1/vision/cam0/depth") == OTHER
    assert router.source("lab/cell1/vision/cam0/objects") == "vision/cam0"
    assert router.source("lab/cell1/hand/event") == "hand"
    assert "lab/cell1/vision/**" in router.subscriptions()


def test_images_drop_the_oldest_states_never_drop():
    inbox = Inbox(KeyRouter(KEYS), image_slots=2)
    for i in range(1000):
        inbox.put("lab/cell1/arm/state", bytes([i % 256]))
    for i in range(5):
        inbox.put("lab/cell1/vision/cam0/image", bytes([i]))
    assert inbox.backlog == 1000
    samples, images, dropped = inbox.take()
    assert len(samples) == 1000 and [s.payload for s in samples[:3]] == [b"\x00", b"\x01", b"\x02"]
    assert [s.payload for s in images] == [b"\x03", b"\x04"]  # the newest two
    assert dropped == {"lab/cell1/vision/cam0/image": 3}
    assert inbox.take() == ([], [], {})
