"""Publishing a recording's messages again, with the timing the recorder saw them arrive.

The first pass sends the recorded bytes unchanged: each message carries its recorded
`run`, `seq` and `t`, so a subscriber sees the same stream the recorder saw (a gap in
the recording is a gap in the replay). With `loop`, every later pass continues the
stream as if the publishers had kept going: per publisher run, `seq` goes on from the
last one (pass k adds k times the run's span of seq numbers), and `t` (and a detection's
`image_t`) move forward by k times the recording's length plus LOOP_GAP_S. A monitor
therefore sees no restart, no gap and no reordering at a loop; the timeline just goes on."""

from __future__ import annotations

import asyncio
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import msgspec
import zenoh

from armhand.client.recordings.wire_recording import WireMessage

# Recorded time between the last message of a pass and the first of the next.
LOOP_GAP_S = 0.1
YIELD_EVERY = 256  # messages published back to back (far behind the pace) between looks at `stop`
_STAMPED_TIMES = ("t", "image_t")


@dataclass
class ReplayProgress:
    passes: int = 0  # passes begun
    published: int = 0
    recorded_s: float = 0.0  # how far into the recording the current pass is
    started: float = field(default_factory=time.monotonic)

    @property
    def elapsed_s(self) -> float:
        return time.monotonic() - self.started


class Restamper:
    """The payload of a message in pass `k` (0: the recorded bytes)."""

    def __init__(self, messages: tuple[WireMessage, ...] | list[WireMessage]) -> None:
        self.period_s = (messages[-1].received - messages[0].received if messages else 0.0) + LOOP_GAP_S
        spans: dict[tuple[str, str], list[int]] = {}
        for message in messages:
            stamp = _stamp(message.payload)
            if stamp is not None:
                run, seq = stamp
                low_high = spans.setdefault((message.key, run), [seq, seq])
                low_high[0], low_high[1] = min(low_high[0], seq), max(low_high[1], seq)
        self.spans = {run: high - low + 1 for run, (low, high) in spans.items()}

    def payload(self, message: WireMessage, k: int) -> bytes:
        if k == 0:
            return message.payload
        try:
            body = msgspec.msgpack.decode(message.payload)
        except msgspec.DecodeError:
            return message.payload  # not msgpack: replayed as recorded
        if not isinstance(body, dict):
            return message.payload
        span = self.spans.get((message.key, body.get("run")))
        if span is not None and isinstance(body.get("seq"), int):
            body["seq"] += k * span
        for name in _STAMPED_TIMES:
            if isinstance(body.get(name), (int, float)) and not isinstance(body.get(name), bool):
                body[name] += k * self.period_s
        return msgspec.msgpack.encode(body)


def _stamp(payload: bytes) -> tuple[str, int] | None:
    try:
        body = msgspec.msgpack.decode(payload)
    except msgspec.DecodeError:
        return None
    if isinstance(body, dict) and isinstance(body.get("run"), str) and isinstance(body.get("seq"), int):
        return body["run"], body["seq"]
    return None


class RawPublishers:
    """One declared Zenoh publisher per key. Congestion control BLOCK: a replay has no device
    loop to protect, so it waits for a slow subscriber rather than drop what it replays."""

    def __init__(self, session: zenoh.Session, keys: list[str]) -> None:
        self.by_key = {
            key: session.declare_publisher(key, congestion_control=zenoh.CongestionControl.BLOCK,
                                           reliability=zenoh.Reliability.RELIABLE)
            for key in keys
        }  # fmt: skip

    def all_matched(self) -> bool:
        return all(p.matching_status.matching for p in self.by_key.values())

    def put(self, key: str, payload: bytes) -> None:
        self.by_key[key].put(payload)

    def undeclare(self) -> None:
        for publisher in self.by_key.values():
            publisher.undeclare()
        self.by_key.clear()


async def wait_for_subscribers(publishers: RawPublishers, timeout_s: float) -> bool:
    """True once every key has a subscriber; False when `timeout_s` passed first."""
    try:
        async with asyncio.timeout(timeout_s):
            while not publishers.all_matched():
                await asyncio.sleep(0.01)
    except TimeoutError:
        return False
    return True


async def replay(messages: list[WireMessage], publish: Callable[[str, bytes], Any], *, prefix: str,
                 rate: float = 1.0, loop: bool = False, stop: asyncio.Event | None = None,
                 progress: ReplayProgress | None = None) -> ReplayProgress:
    """Publish `messages` (in recorded arrival order) under `prefix` at `rate` times their
    recorded pace, once or (with `loop`) until `stop` is set."""
    stop = stop or asyncio.Event()
    progress = progress or ReplayProgress()
    if not messages:
        return progress
    restamper = Restamper(messages)
    clock = asyncio.get_running_loop().time
    first = messages[0].received
    k = 0
    while not stop.is_set():
        progress.passes = k + 1
        start = clock()
        for i, message in enumerate(messages):
            due = start + (message.received - first) / rate
            delay = due - clock()
            # Far behind the pace, still let Ctrl-C in now and then.
            if (delay > 0 or i % YIELD_EVERY == 0) and await _sleep_or_stop(max(delay, 0.0), stop):
                return progress
            publish(f"{prefix}/{message.key}", restamper.payload(message, k))
            progress.published += 1
            progress.recorded_s = message.received - first
        if not loop:
            break
        k += 1
        if await _sleep_or_stop(LOOP_GAP_S / rate, stop):
            break
    return progress


async def _sleep_or_stop(delay: float, stop: asyncio.Event) -> bool:
    """Wait `delay` seconds (0: one turn of the loop); True when `stop` was set meanwhile."""
    if stop.is_set():
        return True
    if delay <= 0:
        await asyncio.sleep(0)
        return stop.is_set()
    try:
        async with asyncio.timeout(delay):
            await stop.wait()
    except TimeoutError:
        return False
    return True
