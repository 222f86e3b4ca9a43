"""The logging thread: every `interval_s` it takes what the inbox holds, decodes it, counts
it (messages per key, gaps by seq), and hands each kind to its logger as one batch.

Decoding and Rerun calls happen here, never on the event loop or a Zenoh thread, so a
slow viewer or a burst of work only grows the inbox; it never delays a subscription.

Besides the picture, every message but camera images is kept as it came off the wire
(`WireLogger`), so a recording can be published again (`armhand replay`) or converted
(`armhand export`) from the very bytes the cell sent."""

from __future__ import annotations

import logging
import threading
import time
from typing import Any

import msgspec
import numpy as np
import rerun as rr

from armhand.client.monitor import entity_paths as paths
from armhand.client.monitor import inbox as kinds
from armhand.client.monitor.event_logging import EventLogger
from armhand.client.monitor.inbox import Inbox, Sample
from armhand.client.monitor.logging_sink import CellLogger
from armhand.client.monitor.streams import StreamStats
from armhand.client.monitor.targets import target_pose
from armhand.client.monitor.vision_logging import VisionLogger
from armhand.kinematics import RV2A
from armhand.schemas.arm import ArmState
from armhand.schemas.coord import CoordState
from armhand.schemas.events import Event
from armhand.schemas.hand import HandState
from armhand.schemas.vision import VisionObjects

_log = logging.getLogger("armhand.monitor")

DECODERS: dict[str, msgspec.msgpack.Decoder] = {
    kinds.ARM_STATE: msgspec.msgpack.Decoder(ArmState),
    kinds.HAND_STATE: msgspec.msgpack.Decoder(HandState),
    kinds.EVENT: msgspec.msgpack.Decoder(Event),
    kinds.COORD_STATE: msgspec.msgpack.Decoder(CoordState),
    kinds.VISION_OBJECTS: msgspec.msgpack.Decoder(VisionObjects),
}
BACKLOG_WARNING = 5000  # samples waiting after a drain: the logging cannot keep up


def well_formed(kind: str, message: Any) -> bool:
    """Shapes the schema leaves open but the logging relies on."""
    if kind == kinds.ARM_STATE:
        return all(len(v) == 6 for v in (message.q, message.pose, message.tool, message.base))
    if kind == kinds.HAND_STATE:
        return len(message.q) == 4 and all(len(row) == 5 for row in message.q)
    return True


class WireLogger:
    """The raw payloads under `/wire/<key below the prefix>`: one row per message with its
    `payload` (the msgpack bytes, untouched) and `received` (UNIX s, this process's clock),
    on the `time` timeline at the publisher's `t` (at `received` when the message does not
    decode). Each such entity holds its `key` (below the prefix) statically, and `/wire`
    itself the prefix the messages came from."""

    def __init__(self, rec: rr.RecordingStream, prefix: str) -> None:
        self.rec = rec
        self.prefix = prefix
        self._paths: dict[str, str] = {}
        rec.log(paths.WIRE, rr.AnyValues(prefix=prefix), static=True)

    def log(self, rows: list[tuple[str, bytes, float, float]]) -> None:
        """rows: (key, payload, received, t) in arrival order; one send per key."""
        by_key: dict[str, list[tuple[str, bytes, float, float]]] = {}
        for row in rows:
            by_key.setdefault(row[0], []).append(row)
        for key, batch in by_key.items():
            _, payloads, received, t = zip(*batch, strict=True)
            self.rec.send_columns(
                self._path(key),
                indexes=[rr.TimeColumn(paths.TIME, timestamp=np.array(t))],
                columns=rr.AnyValues.columns(payload=list(payloads), received=np.array(received)),
            )

    def _path(self, key: str) -> str:
        path = self._paths.get(key)
        if path is None:
            relative = key[len(self.prefix) + 1 :] if key.startswith(self.prefix + "/") else key
            parts = "/".join(rr.escape_entity_path_part(part) for part in relative.split("/"))
            path = self._paths[key] = f"{paths.WIRE}/{parts}"
            self.rec.log(path, rr.AnyValues(key=relative), static=True)
        return path


class LoggingPipeline:
    def __init__(self, inbox: Inbox, cell: CellLogger, events: EventLogger, vision: VisionLogger,
                 *, arm: RV2A, interval_s: float = 0.1) -> None:
        self.inbox = inbox
        self.cell = cell
        self.events = events
        self.vision = vision
        self.arm = arm
        self.interval_s = interval_s
        self.stats = StreamStats()
        self.wire = WireLogger(cell.rec, inbox.router.keys.prefix)
        self.busy_s = 0.0  # CPU time of this thread, for `armhand bench monitor`
        self.batches = 0
        self.logged_states = 0
        self._last_arm_state: ArmState | None = None
        self._warned: set[str] = set()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="armhand-monitor-logging", daemon=True)

    def start(self) -> None:
        self._thread.start()

    def stop(self, timeout: float = 30.0) -> None:
        """Log everything still waiting, then end the thread."""
        self._stop.set()
        self._thread.join(timeout)

    def _run(self) -> None:
        while True:
            stopping = self._stop.wait(self.interval_s)
            started = time.thread_time()
            try:
                self.drain()
            except Exception:  # the monitor keeps going; the traceback says what broke
                _log.exception("logging batch failed")
            self.busy_s += time.thread_time() - started
            if stopping and self.inbox.backlog == 0:
                return

    def drain(self) -> None:
        samples, images, dropped = self.inbox.take()
        for key, count in dropped.items():
            self.stats.of(key).dropped += count
        if not samples and not images:
            return
        self.batches += 1
        arm_states: list[ArmState] = []
        hand_states: list[HandState] = []
        coord_states: list[CoordState] = []
        vision: list[VisionObjects] = []
        wire: list[tuple[str, bytes, float, float]] = []
        for sample in samples:
            message = self._decode(sample)
            stamp = sample.received if message is None else message.t
            wire.append((sample.key, sample.payload, sample.received, stamp))
            if message is None:
                continue
            kind = sample.kind
            if kind == kinds.ARM_STATE:
                arm_states.append(message)
                self._last_arm_state = message
            elif kind == kinds.HAND_STATE:
                hand_states.append(message)
            elif kind == kinds.EVENT:
                self._event(sample, message)
            elif kind == kinds.COORD_STATE:
                coord_states.append(message)
            elif kind == kinds.VISION_OBJECTS:
                vision.append(message)
        self._guarded("arm states", self.cell.log_arm_states, arm_states)
        self._guarded("hand states", self.cell.log_hand_states, hand_states)
        self._guarded("coordinator states", self.events.add_coord_states, coord_states)
        for message in vision:
            self._guarded("vision objects", self.vision.log_objects, message)
        self._guarded("raw messages", self.wire.log, wire)
        for image in images:
            stats = self.stats.of(image.key)
            stats.messages += 1
            stats.bytes += len(image.payload)
            camera = self.inbox.router.source(image.key).split("/", 1)[-1]
            self._guarded("camera image", self.vision.log_image, camera, image.payload, image.received)
        self.logged_states += len(arm_states) + len(hand_states)
        if self.inbox.backlog > BACKLOG_WARNING and "backlog" not in self._warned:
            self._warned.add("backlog")
            self.events.note(
                "warning", f"the logging is {self.inbox.backlog} messages behind (nothing is dropped)", time.time()
            )
        self.events.flush()

    def _decode(self, sample: Sample) -> Any | None:
        stats = self.stats.of(sample.key)
        stats.messages += 1
        stats.bytes += len(sample.payload)
        decoder = DECODERS.get(sample.kind)
        if decoder is None:
            return None  # a key under P/vision/** the monitor does not draw: counted only
        try:
            message = decoder.decode(sample.payload)
        except (msgspec.DecodeError, msgspec.ValidationError, ValueError) as error:
            message, reason = None, str(error)
        else:
            reason = "" if well_formed(sample.kind, message) else "wrong array shapes"
        if reason:
            stats.undecodable += 1
            if sample.key not in self._warned:
                self._warned.add(sample.key)
                self.events.note(
                    "warning",
                    f"{sample.key}: cannot read a message ({reason}); such messages are counted and skipped",
                    sample.received,
                )
            return None
        missing = stats.observe_seq(message.run, message.seq)
        if missing:
            self.events.note(
                "warning",
                f"{sample.key}: {missing} message(s) missing before seq {message.seq} (run {message.run})",
                message.t,
            )
        return message

    def _event(self, sample: Sample, event: Event) -> None:
        source = self.inbox.router.source(sample.key)
        self.events.add_event(source, event)
        if source == "arm":
            pose = target_pose(event, self.arm, self._last_arm_state)
            if pose is not None:
                self._guarded("target", self.cell.log_target, event.t, pose)

    def _guarded(self, what: str, log, *args) -> None:
        if args and isinstance(args[0], list) and not args[0]:
            return  # an empty batch: nothing of that kind arrived
        try:
            log(*args)
        except Exception as error:  # one bad batch must not end the monitor
            _log.exception("logging %s failed", what)
            if what not in self._warned:
                self._warned.add(what)
                self.events.note("error", f"logging {what} failed: {type(error).__name__}: {error}", time.time())
